//! ROS 2's type hash (`RIHS01_…`, REP 2011): the SHA-256 of a message type's description,
//! which rmw_zenoh puts in every topic's key expression from Iron on, so that a subscriber
//! matches only publishers of the very same type.
//!
//! # How it works
//!
//! 1. **Fields.** Each type's `.msg` definition ([`RosMessage::DEFINITION`], the one the
//!    recordings carry) is read line by line: constants (`int32 ADD=0`) are skipped, and each
//!    field becomes its name and a field type: an id from `type_description_interfaces`'
//!    `FieldType` (17 for `string`, 1 for a nested message, plus 48 for a fixed array, 96 for
//!    a bounded and 144 for an unbounded sequence), a capacity, a string capacity and the
//!    nested type's full name. A type with no field gets rosidl's placeholder
//!    `uint8 structure_needs_at_least_one_member`.
//! 2. **Description.** The type's own fields, and those of every type it refers to, directly
//!    or not, sorted by name.
//! 3. **Hash.** The description as the JSON text rosidl writes (keys in declaration order,
//!    `, ` between items and `: ` after keys, no default values), hashed with SHA-256.
//!
//! ```
//! use fruitcount_ros::msg::StringMsg;
//! assert_eq!(
//!     fruitcount_ros::type_hash::rihs01::<StringMsg>().unwrap(),
//!     "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
//! );
//! ```

use crate::msg::RosMessage;
use sha2::{Digest, Sha256};
use std::fmt::Write;

/// One field's type, as `type_description_interfaces/msg/FieldType`.
#[derive(Debug, Clone, PartialEq, Eq)]
struct FieldType {
    type_id: u8,
    capacity: u64,
    string_capacity: u64,
    nested_type_name: String,
}

const NESTED: u8 = 1;
const ARRAY: u8 = 48;
const BOUNDED_SEQUENCE: u8 = 96;
const UNBOUNDED_SEQUENCE: u8 = 144;
const BOUNDED_STRING: u8 = 21;
const BOUNDED_WSTRING: u8 = 22;

/// The id of a primitive `.msg` type.
fn primitive(name: &str) -> Option<u8> {
    Some(match name {
        "int8" => 2,
        "uint8" => 3,
        "int16" => 4,
        "uint16" => 5,
        "int32" => 6,
        "uint32" => 7,
        "int64" => 8,
        "uint64" => 9,
        "float32" => 10,
        "float64" => 11,
        "char" => 13,
        "bool" => 15,
        "byte" => 16,
        "string" => 17,
        "wstring" => 18,
        _ => return None,
    })
}

/// `std_msgs/Header` → `std_msgs/msg/Header`.
fn full_name(name: &str) -> String {
    match name.split_once('/') {
        Some((package, rest)) if !rest.contains('/') => format!("{package}/msg/{rest}"),
        _ => name.to_string(),
    }
}

/// The field type of a `.msg` type token (`uint8[]`, `float64[36]`, `string<=10`,
/// `geometry_msgs/Point[<=4]`).
fn field_type(token: &str) -> Result<FieldType, String> {
    let (base, suffix) = match token.find('[') {
        Some(i) => (&token[..i], Some(&token[i..])),
        None => (token, None),
    };
    let (base, string_capacity, bounded_string) = match base.split_once("<=") {
        Some((b, n)) => (
            b,
            n.parse::<u64>()
                .map_err(|_| format!("`{token}`: a string bound is a number"))?,
            true,
        ),
        None => (base, 0, false),
    };
    let (mut type_id, nested_type_name) = match primitive(base) {
        Some(_) if bounded_string && base == "string" => (BOUNDED_STRING, String::new()),
        Some(_) if bounded_string && base == "wstring" => (BOUNDED_WSTRING, String::new()),
        Some(_) if bounded_string => return Err(format!("`{token}`: only strings take a bound")),
        Some(id) => (id, String::new()),
        None if base.contains('/') => (NESTED, full_name(base)),
        None => return Err(format!("`{token}`: not a type this reader knows")),
    };
    let mut capacity = 0;
    if let Some(s) = suffix {
        let inner = s
            .strip_prefix('[')
            .and_then(|s| s.strip_suffix(']'))
            .ok_or_else(|| format!("`{token}`: an array is `[]`, `[N]` or `[<=N]`"))?;
        let number = |n: &str| {
            n.parse::<u64>()
                .map_err(|_| format!("`{token}`: an array size is a number"))
        };
        if inner.is_empty() {
            type_id += UNBOUNDED_SEQUENCE;
        } else if let Some(n) = inner.strip_prefix("<=") {
            type_id += BOUNDED_SEQUENCE;
            capacity = number(n)?;
        } else {
            type_id += ARRAY;
            capacity = number(inner)?;
        }
    }
    Ok(FieldType {
        type_id,
        capacity,
        string_capacity,
        nested_type_name,
    })
}

/// The fields of a definition, constants and comments left out.
fn fields(definition: &str) -> Result<Vec<(String, FieldType)>, String> {
    let mut out = Vec::new();
    for line in definition.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut words = line.split_whitespace();
        let (Some(token), Some(rest)) = (words.next(), words.next()) else {
            return Err(format!("`{line}`: a field is a type and a name"));
        };
        if rest.contains('=') {
            continue; // a constant: `int32 ADD=0`
        }
        out.push((rest.to_string(), field_type(token)?));
    }
    if out.is_empty() {
        out.push((
            "structure_needs_at_least_one_member".to_string(),
            FieldType {
                type_id: 3,
                capacity: 0,
                string_capacity: 0,
                nested_type_name: String::new(),
            },
        ));
    }
    Ok(out)
}

fn json_string(s: &str, out: &mut String) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_ascii() && !c.is_ascii_control() => out.push(c),
            c => {
                let mut buf = [0u16; 2];
                for u in c.encode_utf16(&mut buf) {
                    let _ = write!(out, "\\u{u:04x}");
                }
            }
        }
    }
    out.push('"');
}

fn individual(name: &str, definition: &str, out: &mut String) -> Result<(), String> {
    out.push_str("{\"type_name\": ");
    json_string(name, out);
    out.push_str(", \"fields\": [");
    for (k, (field, t)) in fields(definition)?.iter().enumerate() {
        if k > 0 {
            out.push_str(", ");
        }
        out.push_str("{\"name\": ");
        json_string(field, out);
        let _ = write!(
            out,
            ", \"type\": {{\"type_id\": {}, \"capacity\": {}, \"string_capacity\": {}, \"nested_type_name\": ",
            t.type_id, t.capacity, t.string_capacity
        );
        json_string(&t.nested_type_name, out);
        out.push_str("}}");
    }
    out.push_str("]}");
    Ok(())
}

/// The JSON text whose SHA-256 is the type hash: the type, then every type it refers to,
/// sorted by name.
///
/// # Errors
/// A definition line this reader cannot parse.
fn hashable_description(types: &[(&str, &str)]) -> Result<String, String> {
    let Some(((name, definition), rest)) = types.split_first() else {
        return Err("no type to describe".into());
    };
    let mut referenced: Vec<(&str, &str)> = rest.to_vec();
    referenced.sort_by(|a, b| a.0.cmp(b.0));
    referenced.dedup_by(|a, b| a.0 == b.0);
    let mut out = String::from("{\"type_description\": ");
    individual(name, definition, &mut out)?;
    out.push_str(", \"referenced_type_descriptions\": [");
    for (k, (n, d)) in referenced.iter().enumerate() {
        if k > 0 {
            out.push_str(", ");
        }
        individual(n, d, &mut out)?;
    }
    out.push_str("]}");
    Ok(out)
}

/// The `RIHS01_<sha256>` type hash of a type given as (name, definition) pairs, the type
/// first and then every type it depends on (as [`crate::msg::Cdr::collect_definitions`] lists
/// them).
///
/// # Errors
/// A definition line this reader cannot parse.
pub fn rihs01_of(types: &[(&str, &str)]) -> Result<String, String> {
    let text = hashable_description(types)?;
    let digest = Sha256::digest(text.as_bytes());
    let mut out = String::from("RIHS01_");
    for b in digest {
        let _ = write!(out, "{b:02x}");
    }
    Ok(out)
}

/// The type hash of `M`.
///
/// # Errors
/// A definition line this reader cannot parse (never for the project's own messages: a test
/// checks each against rosbags' hashes).
pub fn rihs01<M: RosMessage>() -> Result<String, String> {
    let mut defs = Vec::new();
    M::collect_definitions(&mut defs);
    if defs.first().is_none_or(|(name, _)| *name != M::NAME) {
        defs.insert(0, (M::NAME, M::DEFINITION));
    }
    rihs01_of(&defs).map_err(|e| format!("the type hash of {}: {e}", M::NAME))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn field_types_follow_type_description_interfaces() {
        let t = |s: &str| field_type(s).unwrap();
        assert_eq!((t("string").type_id, t("uint8[]").type_id), (17, 3 + 144));
        let a = t("float64[36]");
        assert_eq!((a.type_id, a.capacity), (11 + 48, 36));
        let n = t("geometry_msgs/Point[<=4]");
        assert_eq!((n.type_id, n.capacity), (1 + 96, 4));
        assert_eq!(n.nested_type_name, "geometry_msgs/msg/Point");
        let s = t("string<=10");
        assert_eq!((s.type_id, s.string_capacity), (21, 10));
        assert!(field_type("quaternion").is_err());
        assert!(field_type("int32<=4").is_err());
        assert!(field_type("int32[x]").is_err());
    }

    /// The hashes rosbags 0.10 (`Typestore.hash_rihs01`, an independent implementation)
    /// gives for ROS 2 Jazzy's definitions of the same types; vision_msgs, absent from its
    /// store, is checked from the Python tests against definitions written there.
    #[test]
    fn every_message_hashes_as_rosbags_hashes_jazzys_definitions() {
        use crate::msg::*;
        let table = [
            (
                rihs01::<Time>(),
                "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197",
            ),
            (
                rihs01::<Duration>(),
                "RIHS01_e8d009f659816f758b75334ee1a9ca5b5c0b859843261f14c7f937349599d93b",
            ),
            (
                rihs01::<Header>(),
                "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01",
            ),
            (
                rihs01::<StringMsg>(),
                "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18",
            ),
            (
                rihs01::<Int32>(),
                "RIHS01_b6578ded3c58c626cfe8d1a6fb6e04f706f97e9f03d2727c9ff4e74b1cef0deb",
            ),
            (
                rihs01::<Bool>(),
                "RIHS01_feb91e995ff9ebd09c0cb3d2aed18b11077585839fb5db80193b62d74528f6c9",
            ),
            (
                rihs01::<ColorRgba>(),
                "RIHS01_77a7a5b9ae477306097665106e0413ba74440245b1f3d0c6d6405fe5c7813fe8",
            ),
            (
                rihs01::<Point>(),
                "RIHS01_6963084842a9b04494d6b2941d11444708d892da2f4b09843b9c43f42a7f6881",
            ),
            (
                rihs01::<Vector3>(),
                "RIHS01_cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d",
            ),
            (
                rihs01::<Quaternion>(),
                "RIHS01_8a765f66778c8ff7c8ab94afcc590a2ed5325a1d9a076ffff38fbce36f458684",
            ),
            (
                rihs01::<Pose>(),
                "RIHS01_d501954e9476cea2996984e812054b68026ae0bfae789d9a10b23daf35cc90fa",
            ),
            (
                rihs01::<PoseStamped>(),
                "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8",
            ),
            (
                rihs01::<PoseWithCovariance>(),
                "RIHS01_9a7c0fd234b7f45c6098745ecccd773ca1085670e64107135397aee31c02e1bb",
            ),
            (
                rihs01::<Twist>(),
                "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
            ),
            (
                rihs01::<TwistWithCovariance>(),
                "RIHS01_49f574f033f095d8b6cd1beaca5ca7925e296e84af1716d16c89d38b059c8c18",
            ),
            (
                rihs01::<Transform>(),
                "RIHS01_beb83fbe698636351461f6f35d1abb20010c43d55374d81bd041f1ba2581fddc",
            ),
            (
                rihs01::<TransformStamped>(),
                "RIHS01_0a241f87d04668d94099cbb5ba11691d5ad32c2f29682e4eb5653424bd275206",
            ),
            (
                rihs01::<TfMessage>(),
                "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
            ),
            (
                rihs01::<RegionOfInterest>(),
                "RIHS01_ad16bcba5f9131dcdba6fbded19f726f5440e3c513b4fb586dd3027eeed8abb1",
            ),
            (
                rihs01::<Image>(),
                "RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47",
            ),
            (
                rihs01::<CompressedImage>(),
                "RIHS01_15640771531571185e2efc8a100baf923961a4d15d5569652e6cb6691e8e371a",
            ),
            (
                rihs01::<CameraInfo>(),
                "RIHS01_b3dfd68ff46c9d56c80fd3bd4ed22c7a4ddce8c8348f2f59c299e73118e7e275",
            ),
            (
                rihs01::<Odometry>(),
                "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
            ),
            (
                rihs01::<Path>(),
                "RIHS01_1957a5bb3cee5da65c4e52e52b65a93df227efce4c20f8458b36e73066ca334b",
            ),
            (
                rihs01::<UvCoordinate>(),
                "RIHS01_f27f7ed21fe360c6066944f856b801a0c0d1e94e815b6886444b42d90b196a26",
            ),
            (
                rihs01::<MeshFile>(),
                "RIHS01_7710ece15a148fb7c9b546364cfb215bb06098087bd6394fe5b73a493508f8c4",
            ),
            (
                rihs01::<Marker>(),
                "RIHS01_45b13ccf791f225962bf74e746f9644518855d783a6f42ba0cc14fde2b4f3ce0",
            ),
            (
                rihs01::<MarkerArray>(),
                "RIHS01_86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf",
            ),
            (
                rihs01::<Clock>(),
                "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
            ),
            (
                rihs01::<MultiDofJointTrajectoryPoint>(),
                "RIHS01_6ada1085b5ee64eaa069b074968e69f0e27c8c5e6f5bb0586dd1c834ef0e32b8",
            ),
            (
                rihs01::<MultiDofJointTrajectory>(),
                "RIHS01_3a18fd095292a65cfde8833c72985a30af981f3ec44494655c6267262b443a4a",
            ),
            (
                rihs01::<Empty>(),
                "RIHS01_20b625256f32d5dbc0d04fee44f43c41e51c70d3502f84b4a08e7a9c26a96312",
            ),
        ];
        for (k, (ours, theirs)) in table.iter().enumerate() {
            assert_eq!(ours.as_deref(), Ok(*theirs), "row {k}");
        }
    }

    #[test]
    fn constants_and_comments_are_not_fields_and_an_empty_type_gets_rosidls_placeholder() {
        let f = fields("int32 ADD=0 # add\nint32 action # what\n\n").unwrap();
        assert_eq!(f.len(), 1);
        assert_eq!(f[0].0, "action");
        assert_eq!(
            fields("").unwrap()[0].0,
            "structure_needs_at_least_one_member"
        );
    }
}
