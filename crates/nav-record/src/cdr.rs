//! The ROS 2 wire format of the recorded messages: CDR, little-endian, with the
//! four-byte encapsulation header, and the `ros2msg` definitions that decoders read them by.

/// A CDR buffer being written: the encapsulation header, then the fields, each aligned to
/// its size relative to the end of the header.
pub struct Cdr {
    bytes: Vec<u8>,
}

/// The encapsulation header of little-endian plain CDR.
const HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

impl Default for Cdr {
    fn default() -> Self {
        Self {
            bytes: HEADER.to_vec(),
        }
    }
}

impl Cdr {
    /// The message written so far, header included.
    pub fn into_bytes(self) -> Vec<u8> {
        self.bytes
    }

    fn align(&mut self, size: usize) {
        while !(self.bytes.len() - HEADER.len()).is_multiple_of(size) {
            self.bytes.push(0);
        }
    }

    /// A little-endian scalar's bytes, aligned to its size.
    fn scalar<const N: usize>(&mut self, bytes: [u8; N]) -> &mut Self {
        self.align(N);
        self.bytes.extend_from_slice(&bytes);
        self
    }

    /// A `uint32`.
    pub fn u32(&mut self, x: u32) -> &mut Self {
        self.scalar(x.to_le_bytes())
    }

    /// An `int32`.
    pub fn i32(&mut self, x: i32) -> &mut Self {
        self.scalar(x.to_le_bytes())
    }

    /// A `float32`.
    pub fn f32(&mut self, x: f32) -> &mut Self {
        self.scalar(x.to_le_bytes())
    }

    /// A `float64`.
    pub fn f64(&mut self, x: f64) -> &mut Self {
        self.scalar(x.to_le_bytes())
    }

    /// A `bool`.
    pub fn bool(&mut self, x: bool) -> &mut Self {
        self.bytes.push(u8::from(x));
        self
    }

    /// A `string`: its length with the terminating NUL, the bytes, the NUL.
    pub fn string(&mut self, s: &str) -> &mut Self {
        self.length(s.len() + 1);
        self.bytes.extend_from_slice(s.as_bytes());
        self.bytes.push(0);
        self
    }

    /// The element count of a sequence (`T[]`), before its elements.
    pub fn length(&mut self, n: usize) -> &mut Self {
        // Sequences here are scans and crowds: far below u32::MAX elements.
        self.u32(u32::try_from(n).unwrap_or(u32::MAX))
    }

    /// A `float32[]`.
    pub fn f32_sequence(&mut self, xs: &[f32]) -> &mut Self {
        self.length(xs.len());
        for &x in xs {
            self.f32(x);
        }
        self
    }

    /// A `builtin_interfaces/Time` (or `Duration`) of `ns` nanoseconds.
    pub fn time(&mut self, ns: u64) -> &mut Self {
        let sec = i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX);
        // The remainder is below 1e9.
        self.i32(sec).u32((ns % 1_000_000_000) as u32)
    }

    /// A `std_msgs/Header` at `ns` in `frame`.
    pub fn header(&mut self, ns: u64, frame: &str) -> &mut Self {
        self.time(ns).string(frame)
    }

    /// Three `float64` (a `Point` or a `Vector3`).
    pub fn xyz(&mut self, x: f64, y: f64, z: f64) -> &mut Self {
        self.f64(x).f64(y).f64(z)
    }

    /// A `Quaternion` turning by `yaw` about z.
    pub fn yaw(&mut self, yaw: f64) -> &mut Self {
        let (s, c) = (yaw / 2.0).sin_cos();
        self.f64(0.0).f64(0.0).f64(s).f64(c)
    }
}

/// The separator between a definition and each definition it uses, as `ros2msg` schemas
/// write it.
const SEPARATOR: &str =
    "================================================================================\n";

/// The definitions the recorded messages use, by name.
const DEFINITIONS: [(&str, &str); 18] = [
    ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"),
    ("builtin_interfaces/Duration", "int32 sec\nuint32 nanosec\n"),
    (
        "std_msgs/Header",
        "builtin_interfaces/Time stamp\nstring frame_id\n",
    ),
    (
        "std_msgs/ColorRGBA",
        "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n",
    ),
    ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n"),
    ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"),
    (
        "geometry_msgs/Quaternion",
        "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n",
    ),
    (
        "geometry_msgs/Pose",
        "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
    ),
    (
        "geometry_msgs/Twist",
        "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n",
    ),
    (
        "geometry_msgs/PoseWithCovariance",
        "geometry_msgs/Pose pose\nfloat64[36] covariance\n",
    ),
    (
        "geometry_msgs/TwistWithCovariance",
        "geometry_msgs/Twist twist\nfloat64[36] covariance\n",
    ),
    (
        "geometry_msgs/Transform",
        "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
    ),
    (
        "geometry_msgs/TransformStamped",
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
    ),
    (
        "visualization_msgs/Marker",
        "std_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\n\
         geometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\n\
         builtin_interfaces/Duration lifetime\nbool frame_locked\ngeometry_msgs/Point[] points\n\
         std_msgs/ColorRGBA[] colors\nstring text\nstring mesh_resource\n\
         bool mesh_use_embedded_materials\n",
    ),
    (
        "sensor_msgs/LaserScan",
        "std_msgs/Header header\nfloat32 angle_min\nfloat32 angle_max\n\
         float32 angle_increment\nfloat32 time_increment\nfloat32 scan_time\n\
         float32 range_min\nfloat32 range_max\nfloat32[] ranges\nfloat32[] intensities\n",
    ),
    (
        "tf2_msgs/TFMessage",
        "geometry_msgs/TransformStamped[] transforms\n",
    ),
    (
        "visualization_msgs/MarkerArray",
        "visualization_msgs/Marker[] markers\n",
    ),
    (
        "nav_msgs/Odometry",
        "std_msgs/Header header\nstring child_frame_id\n\
         geometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n",
    ),
];

/// The fields of the definition `name`.
fn fields(name: &str) -> &'static str {
    DEFINITIONS
        .iter()
        .find(|(n, _)| *n == name)
        .map_or("", |(_, f)| f)
}

/// The definitions `name` uses, directly or through others, each once, in first-use order.
fn dependencies(name: &str, found: &mut Vec<&'static str>) {
    for line in fields(name).lines() {
        let type_name = line.split_whitespace().next().unwrap_or("");
        let type_name = type_name.split('[').next().unwrap_or("");
        if let Some((known, _)) = DEFINITIONS.iter().find(|(n, _)| *n == type_name)
            && !found.contains(known)
        {
            found.push(known);
            dependencies(known, found);
        }
    }
}

/// The `ros2msg` schema of the message `name` (e.g. `sensor_msgs/LaserScan`): its fields,
/// then every definition it uses.
pub fn schema(name: &str) -> String {
    let mut used = Vec::new();
    dependencies(name, &mut used);
    let mut text = fields(name).to_string();
    for dep in used {
        text.push_str(SEPARATOR);
        text.push_str(&format!("MSG: {dep}\n"));
        text.push_str(fields(dep));
    }
    text
}

/// The schema name MCAP files give the message `name`: `package/msg/Type`.
pub fn schema_name(name: &str) -> String {
    name.replacen('/', "/msg/", 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_are_aligned_to_their_size_after_the_encapsulation_header() {
        let mut cdr = Cdr::default();
        cdr.bool(true).f64(1.5).string("ab").f32(2.0);
        let bytes = cdr.into_bytes();
        assert_eq!(&bytes[..4], &HEADER);
        // bool at 0, f64 at 8, string length at 16, "ab\0" at 20..23, f32 at 24.
        assert_eq!(bytes[4], 1);
        assert_eq!(&bytes[12..20], &1.5f64.to_le_bytes());
        assert_eq!(&bytes[20..24], &3u32.to_le_bytes());
        assert_eq!(&bytes[24..27], b"ab\0");
        assert_eq!(&bytes[28..32], &2.0f32.to_le_bytes());
        assert_eq!(bytes.len(), 32);
    }

    #[test]
    fn a_schema_lists_each_definition_it_uses_once() {
        let odometry = schema("nav_msgs/Odometry");
        assert!(odometry.starts_with("std_msgs/Header header\n"));
        for dep in [
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "geometry_msgs/Pose",
            "geometry_msgs/Vector3",
            "geometry_msgs/Quaternion",
        ] {
            assert_eq!(
                odometry.matches(&format!("MSG: {dep}\n")).count(),
                1,
                "{dep}"
            );
        }
        assert!(!odometry.contains("ColorRGBA"));
        assert_eq!(schema_name("nav_msgs/Odometry"), "nav_msgs/msg/Odometry");
    }
}
