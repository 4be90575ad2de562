//! The CDR codec against byte layouts worked out by hand from the OMG CDR rules that ROS 2
//! uses (encapsulation header, alignment from the first byte after it, NUL-terminated
//! strings with the NUL counted, u32 sequence lengths), and round trips.

use fruitcount_ros::cdr::{CdrError, CdrReader};
use fruitcount_ros::msg::*;
use proptest::prelude::*;

fn hex(b: &[u8]) -> String {
    b.iter()
        .map(|x| format!("{x:02x}"))
        .collect::<Vec<_>>()
        .join(" ")
}

#[test]
fn string_and_int32_layouts() {
    let s = StringMsg {
        data: "hello".into(),
    };
    assert_eq!(
        hex(&s.encode()),
        "00 01 00 00 06 00 00 00 68 65 6c 6c 6f 00"
    );
    assert_eq!(hex(&Int32 { data: 42 }.encode()), "00 01 00 00 2a 00 00 00");
    assert_eq!(hex(&Int32 { data: -2 }.encode()), "00 01 00 00 fe ff ff ff");
    // The empty string still carries its NUL.
    assert_eq!(
        hex(&StringMsg::default().encode()),
        "00 01 00 00 01 00 00 00 00"
    );
}

#[test]
fn header_layout() {
    let h = Header {
        stamp: Time { sec: 1, nanosec: 2 },
        frame_id: "map".into(),
    };
    assert_eq!(
        hex(&h.encode()),
        "00 01 00 00 01 00 00 00 02 00 00 00 04 00 00 00 6d 61 70 00"
    );
}

#[test]
fn float64_is_aligned_to_8_after_the_encapsulation_header() {
    // Header: sec, nanosec, len = 12 bytes, "ab\0" → 15; x must start at 16 (one pad byte).
    let p = PoseStamped {
        header: Header::at(0, "ab"),
        pose: Pose {
            position: Point {
                x: 1.0,
                y: 0.0,
                z: 0.0,
            },
            orientation: Quaternion::IDENTITY,
        },
    };
    let b = p.encode();
    assert_eq!(b.len(), 4 + 16 + 7 * 8);
    assert_eq!(hex(&b[4 + 12..4 + 16]), "61 62 00 00");
    assert_eq!(&b[4 + 16..4 + 24], &1.0f64.to_le_bytes());
    // The frame id "abcde" ends at 18: padding to 24.
    let q = PoseStamped {
        header: Header::at(0, "abcde"),
        ..p.clone()
    };
    let b = q.encode();
    assert_eq!(b.len(), 4 + 24 + 7 * 8);
    assert_eq!(PoseStamped::decode(&b).as_ref(), Ok(&q));
}

#[test]
fn image_layout() {
    let img = Image {
        header: Header::at(1_500_000_000, "cam"),
        height: 1,
        width: 2,
        encoding: "rgb8".into(),
        is_bigendian: 0,
        step: 6,
        data: Bytes(vec![1, 2, 3, 4, 5, 6]),
    };
    let b = img.encode();
    let expected = [
        "00 01 00 00",                // CDR_LE
        "01 00 00 00 00 65 cd 1d",    // stamp 1 s 500 000 000 ns
        "04 00 00 00 63 61 6d 00",    // "cam"
        "01 00 00 00 02 00 00 00",    // height, width
        "05 00 00 00 72 67 62 38 00", // "rgb8"
        "00",                         // is_bigendian
        "00 00",                      // pad to 4
        "06 00 00 00",                // step
        "06 00 00 00 01 02 03 04 05 06",
    ]
    .join(" ");
    assert_eq!(hex(&b), expected);
    assert_eq!(Image::decode(&b), Ok(img));
}

#[test]
fn big_endian_and_xcdr2_payloads_decode() {
    // CDR_BE Int32 42.
    assert_eq!(
        Int32::decode(&[0, 0, 0, 0, 0, 0, 0, 42]),
        Ok(Int32 { data: 42 })
    );
    // CDR_BE Point: f64 big-endian.
    let mut b = vec![0, 0, 0, 0];
    for v in [1.0f64, -2.0, 0.5] {
        b.extend_from_slice(&v.to_be_bytes());
    }
    assert_eq!(
        Point::decode(&b),
        Ok(Point {
            x: 1.0,
            y: -2.0,
            z: 0.5
        })
    );
    // PLAIN_CDR2_LE: after a u32 a f64 is aligned to 4 only.
    let mut b = vec![0, 7, 0, 0];
    b.extend_from_slice(&7i32.to_le_bytes());
    b.extend_from_slice(&3u32.to_le_bytes());
    assert_eq!(Time::decode(&b), Ok(Time { sec: 7, nanosec: 3 }));
    let mut r = CdrReader::new(&[0, 7, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0xf0, 0x3f]).unwrap();
    assert_eq!(r.u32(), Ok(1));
    assert_eq!(r.f64(), Ok(1.0));
}

#[test]
fn malformed_payloads_are_errors() {
    assert!(matches!(
        Int32::decode(&[0, 1]),
        Err(CdrError::Truncated { .. })
    ));
    assert_eq!(
        Int32::decode(&[0, 0x0a, 0, 0, 1, 0, 0, 0]),
        Err(CdrError::Encapsulation(0x000a))
    );
    // A sequence claiming 2^32-1 elements is refused before allocating.
    let mut b = vec![0, 1, 0, 0];
    b.extend_from_slice(&u32::MAX.to_le_bytes());
    assert!(matches!(
        MarkerArray::decode(&b),
        Err(CdrError::Truncated { .. })
    ));
    // A string without its NUL.
    assert!(matches!(
        StringMsg::decode(&[0, 1, 0, 0, 2, 0, 0, 0, b'a', b'b']),
        Err(CdrError::BadString { .. })
    ));
    // A bool of 2.
    assert!(matches!(
        RegionOfInterest::decode(&[
            0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2
        ]),
        Err(CdrError::BadBool { .. })
    ));
    // Bytes left over: an Int32 payload read as Time fails, a Time read as Int32 too.
    assert!(matches!(
        Int32::decode(&Time { sec: 1, nanosec: 2 }.encode()),
        Err(CdrError::Trailing(4))
    ));
}

#[test]
fn schema_text_lists_each_dependency_once() {
    assert_eq!(
        PoseStamped::schema(),
        [
            "std_msgs/Header header\ngeometry_msgs/Pose pose\n",
            &"=".repeat(80),
            "\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n",
            &"=".repeat(80),
            "\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n",
            &"=".repeat(80),
            "\nMSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
            &"=".repeat(80),
            "\nMSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n",
            &"=".repeat(80),
            "\nMSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n",
        ]
        .concat()
    );
    let odom = Odometry::schema();
    assert_eq!(odom.matches("MSG: std_msgs/Header").count(), 1);
    assert_eq!(odom.matches("MSG: geometry_msgs/Vector3").count(), 1);
    assert!(Marker::schema().starts_with("int32 ARROW=0\n"));
}

fn arb_header() -> impl Strategy<Value = Header> {
    (any::<i32>(), 0u32..1_000_000_000, "[a-z_/]{0,12}").prop_map(|(sec, nanosec, f)| Header {
        stamp: Time { sec, nanosec },
        frame_id: f,
    })
}

proptest! {
    #[test]
    fn odometry_round_trips(h in arb_header(), child in "\\PC{0,8}", v in prop::array::uniform7(-1e6f64..1e6), cov in -1.0f64..1.0) {
        let mut m = Odometry { header: h, child_frame_id: child, ..Default::default() };
        m.pose.pose.position = Point { x: v[0], y: v[1], z: v[2] };
        m.pose.pose.orientation = Quaternion { x: v[3], y: v[4], z: v[5], w: v[6] };
        m.pose.covariance.0[7] = cov;
        m.twist.twist.angular.z = v[1];
        prop_assert_eq!(Odometry::decode(&m.encode()), Ok(m));
    }

    #[test]
    fn image_round_trips(h in arb_header(), w in 0u32..8, hgt in 0u32..8, enc in "[a-zA-Z0-9]{0,6}") {
        let data: Vec<u8> = (0..w * hgt * 3).map(|i| i as u8).collect();
        let m = Image { header: h, height: hgt, width: w, encoding: enc, is_bigendian: 0, step: w * 3, data: Bytes(data) };
        prop_assert_eq!(Image::decode(&m.encode()), Ok(m));
    }

    #[test]
    fn marker_arrays_round_trip(n in 0usize..4, text in "\\PC{0,10}", x in -10.0f64..10.0) {
        let markers = (0..n).map(|i| Marker {
            header: Header::at(i as u64, "world"),
            ns: "fruit".into(),
            id: i as i32,
            marker_type: 2,
            points: vec![Point { x, y: 1.0, z: 2.0 }; i],
            colors: vec![ColorRgba { r: 1.0, g: 0.0, b: 0.0, a: 1.0 }; i],
            text: text.clone(),
            frame_locked: i % 2 == 0,
            ..Default::default()
        }).collect();
        let m = MarkerArray { markers };
        prop_assert_eq!(MarkerArray::decode(&m.encode()), Ok(m));
    }

    /// No byte string makes a decoder panic or allocate past its input.
    #[test]
    fn random_bytes_never_panic(b in prop::collection::vec(any::<u8>(), 0..200)) {
        let _ = Image::decode(&b);
        let _ = Odometry::decode(&b);
        let _ = MarkerArray::decode(&b);
        let _ = CameraInfo::decode(&b);
        let _ = TfMessage::decode(&b);
        let _ = Detection2DArray::decode(&b);
    }
}
