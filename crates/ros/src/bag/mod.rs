//! Reading robot recordings: ROS 2 bags in MCAP and ROS 1 `.bag` files, streamed message by
//! message so a recording larger than memory is fine.
//!
//! [`Recording::open`] recognises the format by its first bytes, lists the topics (from the
//! file's summary or index when it has one), checks that the chosen topic exists and carries
//! `sensor_msgs/PointCloud2`, and then yields decoded [`Frame`]s for the chosen range. A
//! message that does not decode is reported as an error for that message and reading goes on
//! with the next; damage to the container itself (a truncated chunk) ends the stream with an
//! error naming the byte offset.

mod mcap_in;
pub(crate) mod ros1;

use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::ops::Range;
use std::path::{Path, PathBuf};

use gpsort_cloud::Cloud;

use crate::codec;
use crate::pointcloud2::Header;
use crate::{BagError, DecodeError};

/// The two container formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// MCAP (ROS 2's default since Iron; also used with ROS 1 encodings).
    Mcap,
    /// ROS 1 bag, format 2.0.
    Ros1Bag,
}

/// One topic of a recording.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TopicInfo {
    /// Topic name.
    pub name: String,
    /// Message type as written (`sensor_msgs/msg/PointCloud2` or `sensor_msgs/PointCloud2`).
    pub type_name: String,
    /// Message count when the file's summary says it.
    pub messages: Option<u64>,
}

impl TopicInfo {
    /// True if the topic carries PointCloud2.
    pub fn is_pointcloud2(&self) -> bool {
        codec::is_pointcloud2(&self.type_name)
    }
}

/// Which messages to read.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Selection {
    /// The PointCloud2 topic; `None` picks the only one there is.
    pub topic: Option<String>,
    /// Message indices on that topic (0-based, end exclusive); `None` reads all.
    pub range: Option<Range<u64>>,
}

/// One decoded message.
#[derive(Clone, Debug)]
pub struct Frame {
    /// 0-based index of the message on its topic.
    pub index: u64,
    /// When it was recorded (the container's log time), nanoseconds since the epoch.
    pub log_time_ns: u64,
    /// The message's header (stamp and frame).
    pub header: Header,
    /// The decoded cloud.
    pub cloud: Cloud,
}

enum Source {
    Mcap(Box<mcap_in::Stream>),
    Ros1(ros1::MessageStream<BufReader<File>>),
}

/// An open recording, streaming the frames of one PointCloud2 topic.
pub struct Recording {
    path: PathBuf,
    format: Format,
    topics: Vec<TopicInfo>,
    topic: String,
    range: Range<u64>,
    source: Source,
    file_len: u64,
    /// Messages seen on the topic so far.
    seen: u64,
    finished: bool,
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> BagError + '_ {
    move |source| BagError::Io {
        path: path.to_owned(),
        source,
    }
}

/// The format of a recording, from its first bytes.
pub fn sniff(path: &Path) -> Result<Format, BagError> {
    let mut f = File::open(path).map_err(io_err(path))?;
    let mut start = [0u8; 13];
    let mut n = 0;
    while n < start.len() {
        match f.read(&mut start[n..]).map_err(io_err(path))? {
            0 => break,
            k => n += k,
        }
    }
    let start = &start[..n];
    if start.starts_with(mcap_in::MAGIC) {
        Ok(Format::Mcap)
    } else if start.starts_with(ros1::MAGIC) {
        Ok(Format::Ros1Bag)
    } else {
        Err(BagError::UnknownFormat {
            path: path.to_owned(),
            start: start.escape_ascii().to_string(),
        })
    }
}

/// True if the file looks like a recording (MCAP or ROS 1 bag), judged by its first bytes.
pub fn is_recording(path: &Path) -> bool {
    sniff(path).is_ok()
}

/// The topics of a recording. Uses the summary (MCAP) or index (ROS 1) when the file has one;
/// otherwise reads the whole file once.
pub fn topics(path: &Path) -> Result<Vec<TopicInfo>, BagError> {
    let mut t = match sniff(path)? {
        Format::Mcap => mcap_in::topics(path)?,
        Format::Ros1Bag => ros1_topics(path)?,
    };
    t.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(t)
}

fn damaged(path: &Path, d: ros1::Damage) -> BagError {
    BagError::Damaged {
        path: path.to_owned(),
        offset: d.offset,
        problem: d.problem,
    }
}

fn ros1_topics(path: &Path) -> Result<Vec<TopicInfo>, BagError> {
    let mut f = File::open(path).map_err(io_err(path))?;
    let from_index = ros1::read_index(&mut f).map_err(|d| damaged(path, d))?;
    let mut by_topic: Vec<TopicInfo> = Vec::new();
    let mut add = |topic: &str, type_name: &str, n: Option<u64>| match by_topic
        .iter_mut()
        .find(|t| t.name == topic)
    {
        Some(t) => t.messages = t.messages.zip(n).map(|(a, b)| a + b),
        None => by_topic.push(TopicInfo {
            name: topic.to_owned(),
            type_name: type_name.to_owned(),
            messages: n,
        }),
    };
    match from_index {
        Some(index) => {
            for (id, c) in &index.connections {
                add(
                    &c.topic,
                    &c.type_name,
                    Some(*index.counts.get(id).unwrap_or(&0)),
                );
            }
        }
        None => {
            // Not indexed (the recorder died): count by reading everything.
            f.seek(SeekFrom::Start(ros1::MAGIC.len() as u64))
                .map_err(io_err(path))?;
            let mut s = ros1::MessageStream::new(BufReader::new(f));
            let mut counts = std::collections::HashMap::<u32, u64>::new();
            let mut failure = None;
            loop {
                match s.next_message() {
                    Ok(Some(m)) => *counts.entry(m.conn).or_default() += 1,
                    Ok(None) => break,
                    Err(d) => {
                        failure = Some(d);
                        break;
                    }
                }
            }
            if s.connections.is_empty()
                && let Some(d) = failure
            {
                return Err(damaged(path, d));
            }
            for (id, c) in &s.connections {
                add(&c.topic, &c.type_name, Some(*counts.get(id).unwrap_or(&0)));
            }
        }
    }
    Ok(by_topic)
}

fn list(topics: &[TopicInfo]) -> String {
    topics
        .iter()
        .filter(|t| t.is_pointcloud2())
        .map(|t| t.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

impl Recording {
    /// Open a recording and position it at the first selected message.
    pub fn open(path: &Path, selection: &Selection) -> Result<Recording, BagError> {
        let format = sniff(path)?;
        let topics = topics(path)?;
        let topic =
            match &selection.topic {
                Some(t) => {
                    let info = topics.iter().find(|i| &i.name == t).ok_or_else(|| {
                        BagError::NoSuchTopic {
                            path: path.to_owned(),
                            topic: t.clone(),
                            available: list(&topics),
                        }
                    })?;
                    if !info.is_pointcloud2() {
                        return Err(BagError::WrongType {
                            path: path.to_owned(),
                            topic: t.clone(),
                            found: info.type_name.clone(),
                        });
                    }
                    t.clone()
                }
                None => {
                    let clouds: Vec<&TopicInfo> =
                        topics.iter().filter(|t| t.is_pointcloud2()).collect();
                    match clouds.as_slice() {
                        [one] => one.name.clone(),
                        _ => {
                            return Err(BagError::AmbiguousTopic {
                                path: path.to_owned(),
                                available: list(&topics),
                            });
                        }
                    }
                }
            };
        let file = File::open(path).map_err(io_err(path))?;
        let file_len = file.metadata().map_err(io_err(path))?.len();
        let source = match format {
            Format::Mcap => Source::Mcap(Box::new(mcap_in::Stream::new(file))),
            Format::Ros1Bag => {
                let mut r = BufReader::with_capacity(1 << 20, file);
                r.seek(SeekFrom::Start(ros1::MAGIC.len() as u64))
                    .map_err(io_err(path))?;
                Source::Ros1(ros1::MessageStream::new(r))
            }
        };
        Ok(Recording {
            path: path.to_owned(),
            format,
            topics,
            topic,
            range: selection.range.clone().unwrap_or(0..u64::MAX),
            source,
            file_len,
            seen: 0,
            finished: false,
        })
    }

    /// The container format.
    pub fn format(&self) -> Format {
        self.format
    }

    /// Every topic of the recording.
    pub fn topics(&self) -> &[TopicInfo] {
        &self.topics
    }

    /// The topic being read.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// How many frames this will yield, when the summary says how many messages the topic has.
    pub fn expected_frames(&self) -> Option<u64> {
        let n = self
            .topics
            .iter()
            .find(|t| t.name == self.topic)?
            .messages?;
        Some(n.min(self.range.end).saturating_sub(self.range.start))
    }

    /// Bytes of the file read so far and the file's size, for progress when the count is not
    /// known.
    pub fn bytes_read(&self) -> (u64, u64) {
        let at = match &self.source {
            Source::Mcap(s) => s.offset(),
            Source::Ros1(s) => s.offset(),
        };
        (at.min(self.file_len), self.file_len)
    }

    fn message_error(&self, index: u64, time_ns: u64, source: DecodeError) -> BagError {
        BagError::Message {
            path: self.path.clone(),
            topic: self.topic.clone(),
            index,
            time_ns,
            source,
        }
    }

    /// The next raw message on the topic: (encoding is ROS 2 CDR?, log time, bytes).
    fn next_raw(&mut self) -> Result<Option<(bool, u64, Vec<u8>)>, BagError> {
        match &mut self.source {
            Source::Mcap(s) => loop {
                let Some(m) = s.next(&self.path)? else {
                    return Ok(None);
                };
                if m.topic != self.topic {
                    continue;
                }
                let cdr = match m.encoding.as_str() {
                    "cdr" => true,
                    "ros1" => false,
                    other => {
                        return Err(BagError::Encoding {
                            path: self.path.clone(),
                            topic: self.topic.clone(),
                            encoding: other.to_owned(),
                        });
                    }
                };
                return Ok(Some((cdr, m.log_time, m.data)));
            },
            Source::Ros1(s) => loop {
                let m = s.next_message().map_err(|d| damaged(&self.path, d))?;
                let Some(m) = m else { return Ok(None) };
                let Some(c) = s.connections.get(&m.conn) else {
                    return Err(BagError::Damaged {
                        path: self.path.clone(),
                        offset: s.offset(),
                        problem: format!(
                            "message on connection {} that was never declared",
                            m.conn
                        ),
                    });
                };
                if c.topic == self.topic {
                    return Ok(Some((false, m.time_ns, m.data)));
                }
            },
        }
    }
}

impl Iterator for Recording {
    type Item = Result<Frame, BagError>;

    /// The next selected frame. A message that does not decode yields `Some(Err(..))` and the
    /// next call goes on after it; damage to the file yields one error and then `None`.
    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if self.finished || self.seen >= self.range.end {
                return None;
            }
            let (cdr, time, data) = match self.next_raw() {
                Ok(Some(raw)) => raw,
                Ok(None) => {
                    self.finished = true;
                    return None;
                }
                Err(e) => {
                    self.finished = true;
                    return Some(Err(e));
                }
            };
            let index = self.seen;
            self.seen += 1;
            if index < self.range.start {
                continue;
            }
            let decoded = if cdr {
                codec::decode_cdr_owned(data)
            } else {
                codec::decode_ros1_owned(data)
            };
            let result = decoded.and_then(|message| {
                let cloud = message.to_cloud()?;
                Ok(Frame {
                    index,
                    log_time_ns: time,
                    header: message.header,
                    cloud,
                })
            });
            return Some(result.map_err(|e| self.message_error(index, time, e)));
        }
    }
}
