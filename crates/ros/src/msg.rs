//! The ROS 2 message types fruitcount writes and reads, with their `ros2msg` definitions.
//!
//! Each type is declared once, field by field with the field's line of the `.msg` file, so
//! the CDR layout and the definition text written into recordings cannot drift apart.

use crate::cdr::{CdrError, CdrReader, CdrWriter, Result};

/// A value with a CDR encoding.
pub trait Cdr: Sized {
    /// The fewest bytes an encoded value can take (bounds corrupt sequence lengths).
    const MIN_SIZE: usize;
    /// Appends the value.
    fn write(&self, w: &mut CdrWriter);
    /// Reads a value.
    ///
    /// # Errors
    /// When the payload is too short or malformed.
    fn read(r: &mut CdrReader<'_>) -> Result<Self>;
    /// Adds the message types this type depends on (itself included), each once, as
    /// (name, definition).
    fn collect_definitions(_out: &mut Vec<(&'static str, &'static str)>) {}
}

/// A top-level ROS 2 message type.
pub trait RosMessage: Cdr {
    /// Its full name, `package/msg/Type`.
    const NAME: &'static str;
    /// Its own `.msg` definition (fields and constants, no comments).
    const DEFINITION: &'static str;

    /// The `ros2msg` schema: its definition, then every type it depends on, each after a
    /// line of `=` and a `MSG: package/Type` line (the layout rosbag2 writes).
    fn schema() -> String {
        let mut defs = Vec::new();
        Self::collect_definitions(&mut defs);
        let mut s = String::from(Self::DEFINITION);
        for (name, def) in defs.iter().skip(1) {
            s.push_str(&"=".repeat(80));
            s.push_str("\nMSG: ");
            s.push_str(&short_name(name));
            s.push('\n');
            s.push_str(def);
        }
        s
    }

    /// The CDR_LE payload.
    fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::with_capacity(Self::MIN_SIZE);
        self.write(&mut w);
        w.into_bytes()
    }

    /// Decodes a body without its encapsulation header, as DDS delivers samples (`kind` is
    /// the representation identifier, e.g. `0x0001` for `CDR_LE`).
    ///
    /// # Errors
    /// As [`RosMessage::decode`].
    fn decode_body(kind: u16, body: &[u8]) -> Result<Self> {
        let mut r = CdrReader::with_kind(kind, body)?;
        let v = Self::read(&mut r)?;
        r.finish()?;
        Ok(v)
    }

    /// Decodes a whole payload.
    ///
    /// # Errors
    /// Malformed payloads, and payloads with bytes left over.
    fn decode(bytes: &[u8]) -> Result<Self> {
        let mut r = CdrReader::new(bytes)?;
        let v = Self::read(&mut r)?;
        r.finish()?;
        Ok(v)
    }
}

/// `package/msg/Type` → `package/Type`.
pub fn short_name(name: &str) -> String {
    name.replacen("/msg/", "/", 1)
}

macro_rules! primitive {
    ($($t:ty => $w:ident, $r:ident;)*) => {$(
        impl Cdr for $t {
            const MIN_SIZE: usize = std::mem::size_of::<$t>();
            fn write(&self, w: &mut CdrWriter) {
                w.$w(*self);
            }
            fn read(r: &mut CdrReader<'_>) -> Result<Self> {
                r.$r()
            }
        }
    )*};
}
primitive! {
    bool => bool, bool;
    u8 => u8, u8;
    i8 => i8, i8;
    u16 => u16, u16;
    i16 => i16, i16;
    u32 => u32, u32;
    i32 => i32, i32;
    u64 => u64, u64;
    i64 => i64, i64;
    f32 => f32, f32;
    f64 => f64, f64;
}

impl Cdr for String {
    const MIN_SIZE: usize = 4;
    fn write(&self, w: &mut CdrWriter) {
        w.string(self);
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self> {
        r.string()
    }
}

impl<T: Cdr> Cdr for Vec<T> {
    const MIN_SIZE: usize = 4;
    fn write(&self, w: &mut CdrWriter) {
        w.len(self.len());
        for x in self {
            x.write(w);
        }
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self> {
        let n = r.len(T::MIN_SIZE)?;
        // `len` checked that n elements can fit in what is left.
        let mut v = Vec::with_capacity(n.min(r.remaining()));
        for _ in 0..n {
            v.push(T::read(r)?);
        }
        Ok(v)
    }
    fn collect_definitions(out: &mut Vec<(&'static str, &'static str)>) {
        T::collect_definitions(out);
    }
}

impl<T: Cdr, const N: usize> Cdr for [T; N] {
    const MIN_SIZE: usize = N * T::MIN_SIZE;
    fn write(&self, w: &mut CdrWriter) {
        for x in self {
            x.write(w);
        }
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self> {
        let at = r.position();
        let mut v = Vec::with_capacity(N);
        for _ in 0..N {
            v.push(T::read(r)?);
        }
        v.try_into().map_err(|_| CdrError::Truncated {
            at,
            needed: N,
            len: at,
        })
    }
    fn collect_definitions(out: &mut Vec<(&'static str, &'static str)>) {
        T::collect_definitions(out);
    }
}

/// A `uint8[]` field (image data), written and read as one block.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Bytes(pub Vec<u8>);

impl Cdr for Bytes {
    const MIN_SIZE: usize = 4;
    fn write(&self, w: &mut CdrWriter) {
        w.len(self.0.len());
        w.bytes(&self.0);
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self> {
        let n = r.len(1)?;
        Ok(Bytes(r.take(n)?.to_vec()))
    }
}

macro_rules! ros_message {
    ($(
        $(#[$meta:meta])*
        $name:ident = $ros:literal $(, constants $consts:literal)? {
            $( $(#[$fmeta:meta])* $field:ident : $t:ty => $line:literal ),* $(,)?
        }
    )*) => {$(
        $(#[$meta])*
        #[derive(Debug, Clone, Default, PartialEq)]
        pub struct $name {
            $( $(#[$fmeta])* pub $field: $t, )*
        }

        impl Cdr for $name {
            const MIN_SIZE: usize = 0 $( + <$t as Cdr>::MIN_SIZE )*;
            #[allow(unused_variables)]
            fn write(&self, w: &mut CdrWriter) {
                $( self.$field.write(w); )*
            }
            #[allow(unused_variables)]
            fn read(r: &mut CdrReader<'_>) -> Result<Self> {
                Ok(Self { $( $field: <$t as Cdr>::read(r)?, )* })
            }
            fn collect_definitions(out: &mut Vec<(&'static str, &'static str)>) {
                if out.iter().any(|(n, _)| *n == $ros) {
                    return;
                }
                out.push(($ros, <Self as RosMessage>::DEFINITION));
                $( <$t as Cdr>::collect_definitions(out); )*
            }
        }

        impl RosMessage for $name {
            const NAME: &'static str = $ros;
            const DEFINITION: &'static str = concat!($($consts,)? $( $line, "\n", )*);
        }
    )*};
}

ros_message! {
    /// `builtin_interfaces/msg/Time`.
    Time = "builtin_interfaces/msg/Time" {
        /// Seconds.
        sec: i32 => "int32 sec",
        /// Nanoseconds, 0..1e9.
        nanosec: u32 => "uint32 nanosec",
    }

    /// `builtin_interfaces/msg/Duration`.
    Duration = "builtin_interfaces/msg/Duration" {
        /// Seconds.
        sec: i32 => "int32 sec",
        /// Nanoseconds, 0..1e9.
        nanosec: u32 => "uint32 nanosec",
    }

    /// `std_msgs/msg/Header`.
    Header = "std_msgs/msg/Header" {
        /// When.
        stamp: Time => "builtin_interfaces/Time stamp",
        /// In which frame.
        frame_id: String => "string frame_id",
    }

    /// `std_msgs/msg/String`.
    StringMsg = "std_msgs/msg/String" {
        /// The text.
        data: String => "string data",
    }

    /// `std_msgs/msg/Int32`.
    Int32 = "std_msgs/msg/Int32" {
        /// The value.
        data: i32 => "int32 data",
    }

    /// `std_msgs/msg/Bool`.
    Bool = "std_msgs/msg/Bool" {
        /// The value.
        data: bool => "bool data",
    }

    /// `std_msgs/msg/ColorRGBA`.
    ColorRgba = "std_msgs/msg/ColorRGBA" {
        /// Red, 0..1.
        r: f32 => "float32 r",
        /// Green, 0..1.
        g: f32 => "float32 g",
        /// Blue, 0..1.
        b: f32 => "float32 b",
        /// Opacity, 0..1.
        a: f32 => "float32 a",
    }

    /// `geometry_msgs/msg/Point`.
    Point = "geometry_msgs/msg/Point" {
        /// x.
        x: f64 => "float64 x",
        /// y.
        y: f64 => "float64 y",
        /// z.
        z: f64 => "float64 z",
    }

    /// `geometry_msgs/msg/Vector3`.
    Vector3 = "geometry_msgs/msg/Vector3" {
        /// x.
        x: f64 => "float64 x",
        /// y.
        y: f64 => "float64 y",
        /// z.
        z: f64 => "float64 z",
    }

    /// `geometry_msgs/msg/Quaternion` (its default here is the zero quaternion, as in CDR;
    /// use [`Quaternion::IDENTITY`]).
    Quaternion = "geometry_msgs/msg/Quaternion" {
        /// x.
        x: f64 => "float64 x",
        /// y.
        y: f64 => "float64 y",
        /// z.
        z: f64 => "float64 z",
        /// w.
        w: f64 => "float64 w",
    }

    /// `geometry_msgs/msg/Pose`.
    Pose = "geometry_msgs/msg/Pose" {
        /// Position.
        position: Point => "geometry_msgs/Point position",
        /// Orientation.
        orientation: Quaternion => "geometry_msgs/Quaternion orientation",
    }

    /// `geometry_msgs/msg/PoseStamped`.
    PoseStamped = "geometry_msgs/msg/PoseStamped" {
        /// Stamp and frame.
        header: Header => "std_msgs/Header header",
        /// The pose.
        pose: Pose => "geometry_msgs/Pose pose",
    }

    /// `geometry_msgs/msg/PoseWithCovariance`.
    PoseWithCovariance = "geometry_msgs/msg/PoseWithCovariance" {
        /// The pose.
        pose: Pose => "geometry_msgs/Pose pose",
        /// Row-major 6×6 covariance of (x, y, z, rot x, rot y, rot z).
        covariance: Covariance => "float64[36] covariance",
    }

    /// `geometry_msgs/msg/Twist`.
    Twist = "geometry_msgs/msg/Twist" {
        /// Linear velocity.
        linear: Vector3 => "geometry_msgs/Vector3 linear",
        /// Angular velocity.
        angular: Vector3 => "geometry_msgs/Vector3 angular",
    }

    /// `geometry_msgs/msg/TwistWithCovariance`.
    TwistWithCovariance = "geometry_msgs/msg/TwistWithCovariance" {
        /// The twist.
        twist: Twist => "geometry_msgs/Twist twist",
        /// Row-major 6×6 covariance.
        covariance: Covariance => "float64[36] covariance",
    }

    /// `geometry_msgs/msg/Transform`.
    Transform = "geometry_msgs/msg/Transform" {
        /// Translation.
        translation: Vector3 => "geometry_msgs/Vector3 translation",
        /// Rotation.
        rotation: Quaternion => "geometry_msgs/Quaternion rotation",
    }

    /// `geometry_msgs/msg/TransformStamped`: `child_frame_id` expressed in `header.frame_id`.
    TransformStamped = "geometry_msgs/msg/TransformStamped" {
        /// Stamp and parent frame.
        header: Header => "std_msgs/Header header",
        /// The child frame.
        child_frame_id: String => "string child_frame_id",
        /// Parent from child.
        transform: Transform => "geometry_msgs/Transform transform",
    }

    /// `tf2_msgs/msg/TFMessage` (`/tf`, `/tf_static`).
    TfMessage = "tf2_msgs/msg/TFMessage" {
        /// The transforms.
        transforms: Vec<TransformStamped> => "geometry_msgs/TransformStamped[] transforms",
    }

    /// `sensor_msgs/msg/RegionOfInterest`.
    RegionOfInterest = "sensor_msgs/msg/RegionOfInterest" {
        /// Left, px.
        x_offset: u32 => "uint32 x_offset",
        /// Top, px.
        y_offset: u32 => "uint32 y_offset",
        /// Height, px.
        height: u32 => "uint32 height",
        /// Width, px.
        width: u32 => "uint32 width",
        /// Whether to rectify.
        do_rectify: bool => "bool do_rectify",
    }

    /// `sensor_msgs/msg/Image`.
    Image = "sensor_msgs/msg/Image" {
        /// Stamp and optical frame.
        header: Header => "std_msgs/Header header",
        /// Rows.
        height: u32 => "uint32 height",
        /// Columns.
        width: u32 => "uint32 width",
        /// `rgb8`, `bgr8`, `32FC1`, `16UC1`, …
        encoding: String => "string encoding",
        /// Whether multi-byte pixels are big-endian.
        is_bigendian: u8 => "uint8 is_bigendian",
        /// Bytes per row.
        step: u32 => "uint32 step",
        /// The pixels, row by row.
        data: Bytes => "uint8[] data",
    }

    /// `sensor_msgs/msg/CompressedImage` (`image_transport`'s `compressed` and
    /// `compressedDepth`).
    CompressedImage = "sensor_msgs/msg/CompressedImage" {
        /// Stamp and optical frame.
        header: Header => "std_msgs/Header header",
        /// `jpeg`, `png`, `rgb8; jpeg compressed bgr8`, `16UC1; compressedDepth png`, …
        format: String => "string format",
        /// The encoded image.
        data: Bytes => "uint8[] data",
    }

    /// `sensor_msgs/msg/CameraInfo`.
    CameraInfo = "sensor_msgs/msg/CameraInfo" {
        /// Stamp and optical frame.
        header: Header => "std_msgs/Header header",
        /// Rows.
        height: u32 => "uint32 height",
        /// Columns.
        width: u32 => "uint32 width",
        /// `plumb_bob`, …
        distortion_model: String => "string distortion_model",
        /// Distortion coefficients.
        d: Vec<f64> => "float64[] d",
        /// Row-major intrinsic matrix K.
        k: [f64; 9] => "float64[9] k",
        /// Rectification rotation.
        r: [f64; 9] => "float64[9] r",
        /// Row-major 3×4 projection.
        p: [f64; 12] => "float64[12] p",
        /// Horizontal binning.
        binning_x: u32 => "uint32 binning_x",
        /// Vertical binning.
        binning_y: u32 => "uint32 binning_y",
        /// Region of interest.
        roi: RegionOfInterest => "sensor_msgs/RegionOfInterest roi",
    }

    /// `nav_msgs/msg/Odometry`: pose in `header.frame_id`, twist in `child_frame_id`.
    Odometry = "nav_msgs/msg/Odometry" {
        /// Stamp and world frame.
        header: Header => "std_msgs/Header header",
        /// The body frame.
        child_frame_id: String => "string child_frame_id",
        /// World from body.
        pose: PoseWithCovariance => "geometry_msgs/PoseWithCovariance pose",
        /// Body-frame velocities.
        twist: TwistWithCovariance => "geometry_msgs/TwistWithCovariance twist",
    }

    /// `nav_msgs/msg/Path`.
    Path = "nav_msgs/msg/Path" {
        /// Stamp and frame.
        header: Header => "std_msgs/Header header",
        /// The poses in order.
        poses: Vec<PoseStamped> => "geometry_msgs/PoseStamped[] poses",
    }

    /// `visualization_msgs/msg/UVCoordinate`.
    UvCoordinate = "visualization_msgs/msg/UVCoordinate" {
        /// u.
        u: f32 => "float32 u",
        /// v.
        v: f32 => "float32 v",
    }

    /// `visualization_msgs/msg/MeshFile`.
    MeshFile = "visualization_msgs/msg/MeshFile" {
        /// The file's name.
        filename: String => "string filename",
        /// Its bytes.
        data: Bytes => "uint8[] data",
    }

    /// `visualization_msgs/msg/Marker` (the Humble and Jazzy definition).
    Marker = "visualization_msgs/msg/Marker", constants "int32 ARROW=0\nint32 CUBE=1\nint32 SPHERE=2\nint32 CYLINDER=3\nint32 LINE_STRIP=4\nint32 LINE_LIST=5\nint32 CUBE_LIST=6\nint32 SPHERE_LIST=7\nint32 POINTS=8\nint32 TEXT_VIEW_FACING=9\nint32 MESH_RESOURCE=10\nint32 TRIANGLE_LIST=11\nint32 ADD=0\nint32 MODIFY=0\nint32 DELETE=2\nint32 DELETEALL=3\n" {
        /// Stamp and frame.
        header: Header => "std_msgs/Header header",
        /// Namespace.
        ns: String => "string ns",
        /// Id within the namespace.
        id: i32 => "int32 id",
        /// Shape.
        marker_type: i32 => "int32 type",
        /// ADD, DELETE, DELETEALL.
        action: i32 => "int32 action",
        /// Pose.
        pose: Pose => "geometry_msgs/Pose pose",
        /// Size.
        scale: Vector3 => "geometry_msgs/Vector3 scale",
        /// Colour.
        color: ColorRgba => "std_msgs/ColorRGBA color",
        /// How long it stays (0: forever).
        lifetime: Duration => "builtin_interfaces/Duration lifetime",
        /// Whether it follows its frame.
        frame_locked: bool => "bool frame_locked",
        /// Points of list shapes.
        points: Vec<Point> => "geometry_msgs/Point[] points",
        /// Per-point colours.
        colors: Vec<ColorRgba> => "std_msgs/ColorRGBA[] colors",
        /// Texture of TRIANGLE_LIST (a resource name).
        texture_resource: String => "string texture_resource",
        /// Texture of TRIANGLE_LIST (an embedded image).
        texture: CompressedImage => "sensor_msgs/CompressedImage texture",
        /// Texture coordinates of TRIANGLE_LIST.
        uv_coordinates: Vec<UvCoordinate> => "visualization_msgs/UVCoordinate[] uv_coordinates",
        /// Text of TEXT_VIEW_FACING.
        text: String => "string text",
        /// Mesh of MESH_RESOURCE.
        mesh_resource: String => "string mesh_resource",
        /// An embedded mesh.
        mesh_file: MeshFile => "visualization_msgs/MeshFile mesh_file",
        /// Mesh materials.
        mesh_use_embedded_materials: bool => "bool mesh_use_embedded_materials",
    }

    /// `visualization_msgs/msg/MarkerArray`.
    MarkerArray = "visualization_msgs/msg/MarkerArray" {
        /// The markers.
        markers: Vec<Marker> => "visualization_msgs/Marker[] markers",
    }

    /// `vision_msgs/msg/Point2D`.
    Point2D = "vision_msgs/msg/Point2D" {
        /// x.
        x: f64 => "float64 x",
        /// y.
        y: f64 => "float64 y",
    }

    /// `vision_msgs/msg/Pose2D`.
    Pose2D = "vision_msgs/msg/Pose2D" {
        /// Position.
        position: Point2D => "vision_msgs/Point2D position",
        /// Heading.
        theta: f64 => "float64 theta",
    }

    /// `vision_msgs/msg/BoundingBox2D`.
    BoundingBox2D = "vision_msgs/msg/BoundingBox2D" {
        /// Centre, px.
        center: Pose2D => "vision_msgs/Pose2D center",
        /// Width, px.
        size_x: f64 => "float64 size_x",
        /// Height, px.
        size_y: f64 => "float64 size_y",
    }

    /// `vision_msgs/msg/ObjectHypothesis`.
    ObjectHypothesis = "vision_msgs/msg/ObjectHypothesis" {
        /// The class.
        class_id: String => "string class_id",
        /// Confidence.
        score: f64 => "float64 score",
    }

    /// `vision_msgs/msg/ObjectHypothesisWithPose`.
    ObjectHypothesisWithPose = "vision_msgs/msg/ObjectHypothesisWithPose" {
        /// Class and score.
        hypothesis: ObjectHypothesis => "vision_msgs/ObjectHypothesis hypothesis",
        /// The object's pose (in the image's frame).
        pose: PoseWithCovariance => "geometry_msgs/PoseWithCovariance pose",
    }

    /// `vision_msgs/msg/Detection2D`.
    Detection2D = "vision_msgs/msg/Detection2D" {
        /// Stamp and frame.
        header: Header => "std_msgs/Header header",
        /// Class hypotheses.
        results: Vec<ObjectHypothesisWithPose> => "vision_msgs/ObjectHypothesisWithPose[] results",
        /// The box, px.
        bbox: BoundingBox2D => "vision_msgs/BoundingBox2D bbox",
        /// Id.
        id: String => "string id",
    }

    /// `vision_msgs/msg/Detection2DArray`.
    Detection2DArray = "vision_msgs/msg/Detection2DArray" {
        /// Stamp and frame (of the image).
        header: Header => "std_msgs/Header header",
        /// The detections.
        detections: Vec<Detection2D> => "vision_msgs/Detection2D[] detections",
    }

    /// `rosgraph_msgs/msg/Clock`.
    Clock = "rosgraph_msgs/msg/Clock" {
        /// The simulated time.
        clock: Time => "builtin_interfaces/Time clock",
    }

    /// `trajectory_msgs/msg/MultiDOFJointTrajectoryPoint`.
    MultiDofJointTrajectoryPoint = "trajectory_msgs/msg/MultiDOFJointTrajectoryPoint" {
        /// One transform per joint (a UAV: one, its pose).
        transforms: Vec<Transform> => "geometry_msgs/Transform[] transforms",
        /// One twist per joint (may be empty).
        velocities: Vec<Twist> => "geometry_msgs/Twist[] velocities",
        /// One acceleration per joint (may be empty).
        accelerations: Vec<Twist> => "geometry_msgs/Twist[] accelerations",
        /// When the point is to be reached, from the trajectory's start.
        time_from_start: Duration => "builtin_interfaces/Duration time_from_start",
    }

    /// `trajectory_msgs/msg/MultiDOFJointTrajectory`: the organisers' tracker input.
    MultiDofJointTrajectory = "trajectory_msgs/msg/MultiDOFJointTrajectory" {
        /// Stamp and frame.
        header: Header => "std_msgs/Header header",
        /// The joints' names.
        joint_names: Vec<String> => "string[] joint_names",
        /// The points.
        points: Vec<MultiDofJointTrajectoryPoint> => "trajectory_msgs/MultiDOFJointTrajectoryPoint[] points",
    }
}

/// `std_msgs/msg/Empty`: no fields in its `.msg` file; on the wire (as in ROS 2's IDL) one
/// byte, `uint8 structure_needs_at_least_one_member`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Empty;

impl Cdr for Empty {
    const MIN_SIZE: usize = 1;
    fn write(&self, w: &mut CdrWriter) {
        w.u8(0);
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self> {
        r.u8().map(|_| Empty)
    }
    fn collect_definitions(out: &mut Vec<(&'static str, &'static str)>) {
        if !out.iter().any(|(n, _)| *n == Self::NAME) {
            out.push((Self::NAME, Self::DEFINITION));
        }
    }
}

impl RosMessage for Empty {
    const NAME: &'static str = "std_msgs/msg/Empty";
    const DEFINITION: &'static str = "";
}

/// A row-major 6×6 covariance (`float64[36]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Covariance(pub [f64; 36]);

impl Default for Covariance {
    fn default() -> Self {
        Self([0.0; 36])
    }
}

impl Cdr for Covariance {
    const MIN_SIZE: usize = 36 * 8;
    fn write(&self, w: &mut CdrWriter) {
        self.0.write(w);
    }
    fn read(r: &mut CdrReader<'_>) -> Result<Self> {
        Ok(Self(<[f64; 36]>::read(r)?))
    }
}

impl Quaternion {
    /// No rotation.
    pub const IDENTITY: Quaternion = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };
}

impl Time {
    /// The time `ns` nanoseconds after zero.
    pub fn from_nanos(ns: u64) -> Self {
        Self {
            sec: i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX),
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }

    /// Nanoseconds since zero (negative seconds clamp to 0).
    pub fn nanos(&self) -> u64 {
        u64::try_from(self.sec).unwrap_or(0) * 1_000_000_000 + u64::from(self.nanosec)
    }
}

impl Header {
    /// A header at `ns` in `frame`.
    pub fn at(ns: u64, frame: &str) -> Self {
        Self {
            stamp: Time::from_nanos(ns),
            frame_id: frame.to_string(),
        }
    }
}
