//! Errors: one for a single message that cannot be understood, one for a recording (naming the
//! file and where in it), one for the live nodes.

use std::path::PathBuf;

/// Why one serialized message is not a usable `sensor_msgs/PointCloud2` (or is not a valid
/// message of the type it claims at all).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// The bytes end before the message does.
    #[error("message truncated: needed {needed} bytes at offset {offset}, only {available} left")]
    Truncated {
        /// Where the read started.
        offset: usize,
        /// How many bytes it needed.
        needed: usize,
        /// How many were left.
        available: usize,
    },
    /// A length or count in the message is larger than the message itself can hold.
    #[error("{what} of {value} does not fit in a message of {len} bytes")]
    BadLength {
        /// Which length.
        what: &'static str,
        /// Its value.
        value: u64,
        /// The message size.
        len: usize,
    },
    /// A string is not UTF-8.
    #[error("{what} is not UTF-8 text")]
    NotText {
        /// Which string.
        what: &'static str,
    },
    /// The CDR encapsulation header names an encoding other than plain CDR.
    #[error("unsupported CDR encapsulation {0:#06x} (expected 0x0000 or 0x0001, plain CDR)")]
    Encapsulation(u16),
    /// The fields have no `x`, `y` and `z`: this cloud has no geometry gpsort can use.
    #[error("the cloud's fields [{fields}] lack {missing}: gpsort needs x, y and z")]
    MissingXyz {
        /// The field names the message has, comma-separated.
        fields: String,
        /// Which of x, y, z are missing.
        missing: String,
    },
    /// A field's datatype code is not one of PointField's eight.
    #[error("field `{field}` has datatype {datatype}, not one of PointField's 1..=8")]
    BadDatatype {
        /// The field.
        field: String,
        /// Its code.
        datatype: u8,
    },
    /// A field reaches past the end of the point.
    #[error("field `{field}` ends at byte {end}, past point_step {point_step}")]
    FieldOutsidePoint {
        /// The field.
        field: String,
        /// Where it ends.
        end: u64,
        /// The point size.
        point_step: u32,
    },
    /// The layout numbers contradict each other or the data size.
    #[error("layout: {0}")]
    Layout(String),
    /// The middleware could not hand the sample over (e.g. an encoding other than plain CDR).
    #[error("transport: {0}")]
    Transport(String),
    /// Too many points to hold in memory safely.
    #[error("the cloud claims {points} points, more than the {limit} gpsort accepts")]
    TooLarge {
        /// Claimed points.
        points: u64,
        /// The limit.
        limit: u64,
    },
}

/// Reading a recording (ROS 2 MCAP or ROS 1 bag) failed. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// The operating system refused to read the file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
    /// The file is neither MCAP nor a ROS 1 bag (v2.0).
    #[error("{}: not a ROS recording (expected an MCAP file or a ROS 1 bag v2.0; starts with {start:?})", path.display())]
    UnknownFormat {
        /// The file.
        path: PathBuf,
        /// The first bytes, escaped.
        start: String,
    },
    /// The container itself is damaged (bad record, truncated chunk, bad compression).
    #[error("{}: damaged recording at byte {offset}: {problem}", path.display())]
    Damaged {
        /// The file.
        path: PathBuf,
        /// Roughly where.
        offset: u64,
        /// What is wrong.
        problem: String,
    },
    /// The requested topic is not in the recording.
    #[error("{}: no topic `{topic}`; PointCloud2 topics here: [{available}]", path.display())]
    NoSuchTopic {
        /// The file.
        path: PathBuf,
        /// What was asked for.
        topic: String,
        /// The PointCloud2 topics that are there, comma-separated.
        available: String,
    },
    /// No topic was named and the recording has not exactly one PointCloud2 topic.
    #[error("{}: name a topic with --topic; PointCloud2 topics here: [{available}]", path.display())]
    AmbiguousTopic {
        /// The file.
        path: PathBuf,
        /// The PointCloud2 topics, comma-separated (may be empty).
        available: String,
    },
    /// The topic carries another message type.
    #[error("{}: topic `{topic}` carries {found}, not sensor_msgs/PointCloud2", path.display())]
    WrongType {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Its message type.
        found: String,
    },
    /// The topic's messages are not in an encoding gpsort reads (ROS 2 CDR, ROS 1).
    #[error("{}: topic `{topic}` uses message encoding `{encoding}`; gpsort reads cdr and ros1", path.display())]
    Encoding {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The encoding.
        encoding: String,
    },
    /// One message could not be decoded.
    #[error("{}: message {index} on `{topic}` (t = {time_ns} ns): {source}", path.display())]
    Message {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// 0-based index of the message on its topic.
        index: u64,
        /// Log time in nanoseconds.
        time_ns: u64,
        /// What is wrong.
        #[source]
        source: DecodeError,
    },
}

/// Writing a Foxglove recording failed.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// The operating system refused.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP writer refused.
    #[error("{}: {message}", path.display())]
    Mcap {
        /// The file.
        path: PathBuf,
        /// What the writer said.
        message: String,
    },
    /// An object's indices point outside its cloud.
    #[error("object {object} has point index {index}, but the cloud has {len} points")]
    BadIndex {
        /// Which object.
        object: usize,
        /// The index.
        index: u32,
        /// Cloud size.
        len: usize,
    },
}
