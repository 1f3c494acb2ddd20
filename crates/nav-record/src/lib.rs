//! nav-record: episodes as MCAP files of ROS 2 messages, for the tools robotics people use
//! (Foxglove, `ros2 bag`, the MCAP readers).
//!
//! What it is for: one file per episode with the robot's scan (`/scan`,
//! `sensor_msgs/LaserScan`), odometry (`/odom`, `nav_msgs/Odometry`), the command it drove
//! with (`/cmd_vel`, `geometry_msgs/Twist`), its pose as a transform (`/tf`,
//! `tf2_msgs/TFMessage`, `odom` to `base_link`) and the pedestrians (`/pedestrians`,
//! `visualization_msgs/MarkerArray`, cylinders), all stamped with the simulated time, in
//! CDR with their `ros2msg` schemas. The map frame of the simulator is the `odom` frame.
//! What it is not for: reading recordings (any MCAP reader does that) or choosing what to
//! record (the callers: `nav-eval --record`, the Python env).

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use mcap::records::MessageHeader;
use nav_plan::scan::LaserScan;

pub mod cdr;

use cdr::{Cdr, schema, schema_name};

/// What one recorded step holds.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    /// Simulated time since the episode's start (ns).
    pub time_ns: u64,
    /// The robot's pose `(x, y, heading)` in the map frame.
    pub pose: [f32; 3],
    /// The robot's velocity `(v, w)` (m/s, rad/s).
    pub velocity: [f32; 2],
    /// The command the robot was given at this step `(v, w)`.
    pub command: [f32; 2],
    /// The scan taken at `pose` (a sensor with no minimum range: `range_min` is recorded
    /// as 0).
    pub scan: &'a LaserScan,
    /// Pedestrians: centre and radius (m).
    pub pedestrians: &'a [([f32; 2], f32)],
}

/// Why an episode could not be recorded.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The MCAP writer failed.
    #[error("{}: writing the recording: {cause}", path.display())]
    Mcap {
        /// The recording's path.
        path: PathBuf,
        /// What failed.
        cause: mcap::McapError,
    },
    /// The file could not be written.
    #[error(transparent)]
    File(#[from] fileio::FileError),
    /// A frame holds a value that is not finite.
    #[error("{}: step {step}: {what} is not finite", path.display())]
    NotFinite {
        /// The recording's path.
        path: PathBuf,
        /// The step.
        step: usize,
        /// The field.
        what: &'static str,
    },
}

/// The topics of a recording, their message types, in channel order.
pub const TOPICS: [(&str, &str); 5] = [
    ("/scan", "sensor_msgs/LaserScan"),
    ("/odom", "nav_msgs/Odometry"),
    ("/cmd_vel", "geometry_msgs/Twist"),
    ("/tf", "tf2_msgs/TFMessage"),
    ("/pedestrians", "visualization_msgs/MarkerArray"),
];

/// The fixed frame of a recording (the simulator's map frame).
pub const ODOM_FRAME: &str = "odom";
/// The robot's frame (the scan's too: the LiDAR sits at the robot's centre).
pub const ROBOT_FRAME: &str = "base_link";
/// Height of a pedestrian's cylinder (m).
const PEDESTRIAN_HEIGHT_M: f64 = 1.7;

/// The nanoseconds of a control period of `dt_s` seconds, to the microsecond (an `f32`
/// period such as 0.2 s is not exact in binary).
pub fn period_ns(dt_s: f32) -> u64 {
    (f64::from(dt_s) * 1e6).round().max(0.0) as u64 * 1000
}

/// One episode being recorded, in memory until [`Episode::finish`] writes it atomically.
pub struct Episode {
    path: PathBuf,
    writer: mcap::Writer<Cursor<Vec<u8>>>,
    channels: [u16; TOPICS.len()],
    steps: usize,
}

impl Episode {
    /// A new recording that [`Episode::finish`] writes to `path`.
    pub fn new(path: &Path) -> Result<Self, RecordError> {
        let mcap_error = |cause| RecordError::Mcap {
            path: path.to_path_buf(),
            cause,
        };
        let mut writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library("nav-record")
            .compression(None)
            .create(Cursor::new(Vec::new()))
            .map_err(mcap_error)?;
        let mut channels = [0; TOPICS.len()];
        for (channel, (topic, message)) in channels.iter_mut().zip(TOPICS) {
            let schema_id = writer
                .add_schema(&schema_name(message), "ros2msg", schema(message).as_bytes())
                .map_err(mcap_error)?;
            *channel = writer
                .add_channel(schema_id, topic, "cdr", &BTreeMap::new())
                .map_err(mcap_error)?;
        }
        Ok(Self {
            path: path.to_path_buf(),
            writer,
            channels,
            steps: 0,
        })
    }

    /// Steps recorded so far.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Records one step: a message on every topic, all stamped `frame.time_ns`.
    pub fn record(&mut self, frame: &Frame<'_>) -> Result<(), RecordError> {
        self.check(frame)?;
        let ns = frame.time_ns;
        let messages = [
            scan_message(frame, ns),
            odometry_message(frame, ns),
            twist_message(frame.command),
            tf_message(frame, ns),
            pedestrians_message(frame, ns),
        ];
        for (channel, data) in self.channels.iter().zip(messages) {
            let header = MessageHeader {
                channel_id: *channel,
                // One message per topic and step: the step number is the sequence.
                sequence: u32::try_from(self.steps).unwrap_or(u32::MAX),
                log_time: ns,
                publish_time: ns,
            };
            self.writer
                .write_to_known_channel(&header, &data)
                .map_err(|cause| RecordError::Mcap {
                    path: self.path.clone(),
                    cause,
                })?;
        }
        self.steps += 1;
        Ok(())
    }

    /// Finishes the file and writes it to its path (temporary file and rename).
    pub fn finish(mut self) -> Result<PathBuf, RecordError> {
        self.writer.finish().map_err(|cause| RecordError::Mcap {
            path: self.path.clone(),
            cause,
        })?;
        let bytes = self.writer.into_inner().into_inner();
        fileio::write_atomic(&self.path, &bytes)?;
        Ok(self.path)
    }

    fn check(&self, frame: &Frame<'_>) -> Result<(), RecordError> {
        let fields: [(&'static str, bool); 5] = [
            ("pose", frame.pose.iter().all(|x| x.is_finite())),
            ("velocity", frame.velocity.iter().all(|x| x.is_finite())),
            ("command", frame.command.iter().all(|x| x.is_finite())),
            (
                "a pedestrian",
                frame
                    .pedestrians
                    .iter()
                    .all(|(c, r)| c.iter().all(|x| x.is_finite()) && r.is_finite()),
            ),
            (
                "a scan setting",
                [
                    frame.scan.angle_min,
                    frame.scan.angle_increment,
                    frame.scan.range_max,
                ]
                .iter()
                .all(|x| x.is_finite()),
            ),
        ];
        match fields.iter().find(|(_, ok)| !ok) {
            Some((what, _)) => Err(RecordError::NotFinite {
                path: self.path.clone(),
                step: self.steps,
                what,
            }),
            None => Ok(()),
        }
    }
}

fn scan_message(frame: &Frame<'_>, ns: u64) -> Vec<u8> {
    let s = frame.scan;
    let beams = s.ranges.len().max(1) as f32;
    let mut m = Cdr::default();
    m.header(ns, ROBOT_FRAME)
        .f32(s.angle_min)
        .f32(s.angle_min + s.angle_increment * (beams - 1.0))
        .f32(s.angle_increment)
        .f32(0.0)
        .f32(0.0)
        .f32(0.0)
        .f32(s.range_max)
        .f32_sequence(&s.ranges)
        .f32_sequence(&[]);
    m.into_bytes()
}

fn odometry_message(frame: &Frame<'_>, ns: u64) -> Vec<u8> {
    let [x, y, heading] = frame.pose.map(f64::from);
    let [v, w] = frame.velocity.map(f64::from);
    let mut m = Cdr::default();
    m.header(ns, ODOM_FRAME).string(ROBOT_FRAME);
    m.xyz(x, y, 0.0).yaw(heading);
    for _ in 0..36 {
        m.f64(0.0);
    }
    m.xyz(v, 0.0, 0.0).xyz(0.0, 0.0, w);
    for _ in 0..36 {
        m.f64(0.0);
    }
    m.into_bytes()
}

fn twist_message(command: [f32; 2]) -> Vec<u8> {
    let [v, w] = command.map(f64::from);
    let mut m = Cdr::default();
    m.xyz(v, 0.0, 0.0).xyz(0.0, 0.0, w);
    m.into_bytes()
}

fn tf_message(frame: &Frame<'_>, ns: u64) -> Vec<u8> {
    let [x, y, heading] = frame.pose.map(f64::from);
    let mut m = Cdr::default();
    m.length(1)
        .header(ns, ODOM_FRAME)
        .string(ROBOT_FRAME)
        .xyz(x, y, 0.0)
        .yaw(heading);
    m.into_bytes()
}

/// `visualization_msgs/Marker` actions and types used here.
const MARKER_ADD: i32 = 0;
const MARKER_DELETE_ALL: i32 = 3;
const MARKER_CYLINDER: i32 = 3;

fn pedestrians_message(frame: &Frame<'_>, ns: u64) -> Vec<u8> {
    let mut m = Cdr::default();
    // A delete-all first, so that walkers who left (recorded crowds) leave the display too.
    m.length(frame.pedestrians.len() + 1);
    marker(&mut m, ns, 0, MARKER_DELETE_ALL, ([0.0, 0.0], 0.0));
    for (k, &pedestrian) in frame.pedestrians.iter().enumerate() {
        let id = i32::try_from(k + 1).unwrap_or(i32::MAX);
        marker(&mut m, ns, id, MARKER_ADD, pedestrian);
    }
    m.into_bytes()
}

fn marker(m: &mut Cdr, ns: u64, id: i32, action: i32, (centre, radius): ([f32; 2], f32)) {
    let d = 2.0 * f64::from(radius);
    m.header(ns, ODOM_FRAME)
        .string("pedestrians")
        .i32(id)
        .i32(MARKER_CYLINDER)
        .i32(action)
        .xyz(
            f64::from(centre[0]),
            f64::from(centre[1]),
            PEDESTRIAN_HEIGHT_M / 2.0,
        )
        .yaw(0.0)
        .xyz(d, d, PEDESTRIAN_HEIGHT_M)
        .f32(0.84)
        .f32(0.15)
        .f32(0.16)
        .f32(0.9)
        .time(0)
        .bool(false)
        .length(0)
        .length(0)
        .string("")
        .string("")
        .bool(false);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame<'a>(k: u64, scan: &'a LaserScan, pedestrians: &'a [([f32; 2], f32)]) -> Frame<'a> {
        Frame {
            time_ns: period_ns(0.2) * k,
            pose: [1.0, 2.0, 0.5],
            velocity: [0.3, 0.1],
            command: [0.3, 0.1],
            scan,
            pedestrians,
        }
    }

    #[test]
    fn an_episode_holds_one_message_per_topic_and_step_at_the_step_times() {
        let dir = std::env::temp_dir().join(format!("nav-record-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("run.mcap");
        let ranges = LaserScan::empty(8, 25.0);
        let walkers = [([4.0, 5.0], 0.25)];
        let mut episode = Episode::new(&path).unwrap();
        for k in 1..=3 {
            episode.record(&frame(k, &ranges, &walkers)).unwrap();
        }
        assert_eq!(episode.steps(), 3);
        assert_eq!(episode.finish().unwrap(), path);
        let bytes = std::fs::read(&path).unwrap();
        let mut counts = BTreeMap::new();
        for message in mcap::MessageStream::new(&bytes).unwrap() {
            let message = message.unwrap();
            assert_eq!(message.log_time % 200_000_000, 0);
            assert_eq!(message.channel.message_encoding, "cdr");
            *counts.entry(message.channel.topic.clone()).or_insert(0) += 1;
        }
        let expected: BTreeMap<String, i32> =
            TOPICS.iter().map(|(t, _)| (t.to_string(), 3)).collect();
        assert_eq!(counts, expected);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_value_that_is_not_finite_is_an_error_naming_the_field_and_step() {
        let path = std::env::temp_dir().join("nav-record-never-written.mcap");
        let mut episode = Episode::new(&path).unwrap();
        let ranges = LaserScan::empty(4, 25.0);
        episode.record(&frame(1, &ranges, &[])).unwrap();
        let mut bad = frame(2, &ranges, &[]);
        bad.pose[1] = f32::NAN;
        let err = episode.record(&bad).unwrap_err().to_string();
        assert!(err.contains("step 1: pose is not finite"), "{err}");
        assert!(err.contains("nav-record-never-written.mcap"), "{err}");
    }
}
