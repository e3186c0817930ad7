//! A ROS 2 node without a ROS install: DDS (RTPS over UDP) through the pure-Rust `rustdds`,
//! with the ROS 2 graph conventions from `ros2-client` — topic `/a/b` is the DDS topic
//! `rt/a/b`, type `pkg/msg/T` is `pkg::msg::dds_::T_`, payloads are plain CDR.
//!
//! Serialization is not serde's: the readers and writers carry raw CDR bodies (see
//! [`adapters`]), so a PointCloud2 is decoded and encoded by this crate's own codec
//! ([`crate::codec`], [`crate::markers`]) in one pass over its bytes, as for ROS 1 and bags.
//!
//! Quality of service (docs/ros.md has the measurements), [`Qos`]: by default the input is
//! subscribed and the labelled cloud and markers are published *reliable, keep last 1,
//! volatile*. A 640×480 cloud is 6 MB, thousands of RTPS fragments: best effort loses the
//! whole sample with any one fragment lost, reliable repairs them. A reliable writer matches
//! both reliable and best-effort subscribers (RViz2's default is reliable). [`Qos::SensorData`]
//! is best effort both ways, as ROS 2's `SensorDataQoS`: it matches drivers publishing that
//! way, and a best-effort writer never waits for repairs. Keep-last-1 on the reader is the ROS 1
//! node's one-slot mailbox: when labelling is slower than the sensor the newest frame wins, and
//! the frames never seen are counted from the gaps in the writer's sequence numbers.
//!
//! Faults stay local: a sample that does not decode is returned as an error for that sample
//! and the subscription goes on; a peer that vanishes is dropped by DDS when its lease ends
//! (keep-last-1 writers never wait for it).

pub mod adapters;
pub mod text;

use std::collections::HashMap;
use std::net::{IpAddr, Ipv4Addr};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use ros2_client::{Context, MessageTypeName, Name, Node, NodeName, NodeOptions};
use rustdds::mio1;
use rustdds::policy::{Durability, History, Reliability, ResourceLimits};
use rustdds::{DomainParticipantBuilder, GUID, QosPolicies, QosPolicyBuilder, TopicKind};

use crate::DecodeError;
use crate::pointcloud2::PointCloud2;
use adapters::{CdrBody, RawCdrOut, SampleIn};

/// Why the node could not start, subscribe or advertise.
#[derive(Debug, thiserror::Error)]
pub enum Ros2Error {
    /// DDS refused to create an entity (participant, topic, reader, writer).
    #[error("DDS: cannot create {what}: {detail}")]
    Create {
        /// Which entity.
        what: String,
        /// Why (rustdds' or ros2-client's message).
        detail: String,
    },
    /// A topic or node name is not a valid ROS 2 name.
    #[error("`{name}` is not a valid ROS 2 name: {detail}")]
    Name {
        /// The name.
        name: String,
        /// Why.
        detail: String,
    },
    /// The configuration from the environment is unusable.
    #[error("{0}")]
    Config(String),
}

fn create(what: impl Into<String>) -> impl FnOnce(String) -> Ros2Error {
    let what = what.into();
    move |detail| Ros2Error::Create { what, detail }
}

/// How to join the ROS 2 graph.
#[derive(Clone, Debug)]
pub struct Ros2Config {
    /// `ROS_DOMAIN_ID` (0..=232).
    pub domain_id: u16,
    /// Node name, e.g. `/gpsort`.
    pub name: String,
    /// Discover and talk on 127.0.0.1 only (`ROS_LOCALHOST_ONLY=1` or
    /// `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`, as for ROS 2 itself).
    pub localhost_only: bool,
    /// Requested `SO_RCVBUF` and `SO_SNDBUF` of the UDP sockets, bytes (the kernel caps it at
    /// `net.core.rmem_max` / `wmem_max`; see docs/ros.md for what 6 MB clouds need).
    pub socket_buffer: usize,
    /// Reliability of the input and the outputs.
    pub qos: Qos,
}

/// Reliability of every topic of the node (all keep last 1, volatile).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Qos {
    /// Reliable: lost fragments are repaired; matches every subscriber.
    #[default]
    Reliable,
    /// Best effort both ways (ROS 2's `SensorDataQoS`): matches best-effort publishers;
    /// reliable subscribers do not match its outputs.
    SensorData,
}

impl Ros2Config {
    /// Defaults, then `ROS_DOMAIN_ID`, `ROS_LOCALHOST_ONLY`, `ROS_AUTOMATIC_DISCOVERY_RANGE`.
    pub fn from_env(name: &str) -> Result<Self, Ros2Error> {
        let var = |k: &str| std::env::var(k).ok().filter(|v| !v.is_empty());
        let domain_id = match var("ROS_DOMAIN_ID") {
            None => 0,
            Some(v) => v
                .trim()
                .parse::<u16>()
                .ok()
                .filter(|d| *d <= 232)
                .ok_or_else(|| {
                    Ros2Error::Config(format!("ROS_DOMAIN_ID `{v}` is not a number in 0..=232"))
                })?,
        };
        let localhost_only = var("ROS_LOCALHOST_ONLY").is_some_and(|v| v.trim() == "1")
            || var("ROS_AUTOMATIC_DISCOVERY_RANGE")
                .is_some_and(|v| v.trim().eq_ignore_ascii_case("localhost"));
        Ok(Ros2Config {
            domain_id,
            name: name.to_string(),
            localhost_only,
            socket_buffer: DomainParticipantBuilder::DEFAULT_SOCKET_RECEIVE_BUFFER_SIZE,
            qos: Qos::Reliable,
        })
    }
}

/// The reader's QoS: [`qos`] with a resource limit of one sample. RustDDS trims a topic's
/// receive cache to its resource limit (64 samples by default), not to its history depth:
/// without the limit a node slower than its camera took every queued 6 MB sample in order, and
/// the lag and memory grew for as long as it ran (measured: 3.6 s and 700 MB after 6 s at
/// 15 Hz, docs/ros.md). With it the newest sample wins, as keep-last-1 means. Writers do not
/// get the limit: there RustDDS reads it as the reliable send window.
fn reader_qos(best_effort: bool) -> QosPolicies {
    let limit = ResourceLimits {
        max_samples: 1,
        max_instances: 1,
        max_samples_per_instance: 1,
    };
    QosPolicyBuilder::new()
        .resource_limits(limit)
        .build()
        .modify_by(&qos(best_effort))
}

/// Keep last 1, volatile; best effort or reliable.
fn qos(best_effort: bool) -> QosPolicies {
    let reliability = if best_effort {
        Reliability::BestEffort
    } else {
        Reliability::Reliable {
            max_blocking_time: Duration::from_millis(100).into(),
        }
    };
    QosPolicyBuilder::new()
        .reliability(reliability)
        .history(History::KeepLast { depth: 1 })
        .durability(Durability::Volatile)
        .build()
}

/// A ROS 2 message type: package and name, e.g. `sensor_msgs`, `PointCloud2`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MsgType {
    /// Package.
    pub package: &'static str,
    /// Type name.
    pub name: &'static str,
}

/// `sensor_msgs/msg/PointCloud2`.
pub const POINTCLOUD2: MsgType = MsgType {
    package: "sensor_msgs",
    name: "PointCloud2",
};

/// `visualization_msgs/msg/MarkerArray`.
pub const MARKER_ARRAY: MsgType = MsgType {
    package: "visualization_msgs",
    name: "MarkerArray",
};

impl MsgType {
    /// The DDS type name, e.g. `sensor_msgs::msg::dds_::PointCloud2_`.
    pub fn dds_name(self) -> String {
        MessageTypeName::new(self.package, self.name).dds_msg_type()
    }
}

/// A live ROS 2 node: one DDS participant, its publishers by topic.
pub struct Ros2Node {
    // Field order is drop order: writers before the node before the context.
    writers: Mutex<HashMap<String, rustdds::no_key::DataWriter<CdrBody, RawCdrOut>>>,
    publisher: rustdds::Publisher,
    subscriber: rustdds::Subscriber,
    node_name: NodeName,
    _node: Node,
    context: Context,
    config: Ros2Config,
    published: AtomicU64,
    publish_failed: AtomicU64,
}

impl Ros2Node {
    /// Join the graph: a DDS participant in the configured domain (loopback only when asked)
    /// and a ROS 2 node of the configured name.
    pub fn start(config: Ros2Config) -> Result<Ros2Node, Ros2Error> {
        let mut builder = DomainParticipantBuilder::new(config.domain_id)
            .socket_receive_buffer_size(config.socket_buffer)
            .socket_send_buffer_size(config.socket_buffer);
        if config.localhost_only {
            builder = builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
        }
        let participant = builder
            .build()
            .map_err(|e| create("the domain participant")(e.to_string()))?;
        let dds_qos = qos(config.qos == Qos::SensorData);
        let publisher = participant
            .create_publisher(&dds_qos)
            .map_err(|e| create("a publisher")(e.to_string()))?;
        let subscriber = participant
            .create_subscriber(&dds_qos)
            .map_err(|e| create("a subscriber")(e.to_string()))?;
        let context = Context::from_domain_participant(participant)
            .map_err(|e| create("the ROS 2 context")(e.to_string()))?;
        let (ns, base) = split_name(&config.name);
        let node_name = NodeName::new(ns, base).map_err(|e| Ros2Error::Name {
            name: config.name.clone(),
            detail: format!("{e:?}"),
        })?;
        let node = context
            .new_node(node_name.clone(), NodeOptions::new().enable_rosout(false))
            .map_err(|e| create(format!("the node {}", config.name))(format!("{e:?}")))?;
        Ok(Ros2Node {
            writers: Mutex::new(HashMap::new()),
            publisher,
            subscriber,
            node_name,
            _node: node,
            context,
            config,
            published: AtomicU64::new(0),
            publish_failed: AtomicU64::new(0),
        })
    }

    /// The configuration it started with.
    pub fn config(&self) -> &Ros2Config {
        &self.config
    }

    fn topic(
        &self,
        topic: &str,
        ty: MsgType,
        qos: &QosPolicies,
    ) -> Result<rustdds::Topic, Ros2Error> {
        let (ns, base) = split_name(topic);
        let name = Name::new(ns, base).map_err(|e| Ros2Error::Name {
            name: topic.to_string(),
            detail: format!("{e:?}"),
        })?;
        let dds_name = name.to_dds_name("rt", &self.node_name, "");
        self.context
            .domain_participant()
            .create_topic(dds_name.clone(), ty.dds_name(), qos, TopicKind::NoKey)
            .map_err(|e| create(format!("topic {dds_name}"))(e.to_string()))
    }

    /// Offer `topic` (keep last 1, volatile, reliable unless [`Qos::SensorData`]).
    pub fn advertise(&self, topic: &str, ty: MsgType) -> Result<(), Ros2Error> {
        let q = qos(self.config.qos == Qos::SensorData);
        let t = self.topic(topic, ty, &q)?;
        let w = self
            .publisher
            .create_datawriter_no_key::<CdrBody, RawCdrOut>(&t, Some(q))
            .map_err(|e| create(format!("a writer for {topic}"))(e.to_string()))?;
        self.writers
            .lock()
            .expect("writers lock")
            .insert(topic.to_string(), w);
        Ok(())
    }

    /// Send one CDR message (little-endian, encapsulation header included, as
    /// [`crate::codec::encode_cdr`] writes it) on an advertised topic. A failure is logged and
    /// counted, never fatal: returns whether it was handed to DDS.
    pub fn publish(&self, topic: &str, cdr: Vec<u8>) -> bool {
        let writers = self.writers.lock().expect("writers lock");
        let Some(w) = writers.get(topic) else {
            tracing::warn!("ROS 2: publish on {topic}, which was never advertised");
            return false;
        };
        let result = CdrBody::from_encoded(cdr)
            .and_then(|body| w.write(body, None).map_err(|e| format!("{e:?}")));
        match result {
            Ok(()) => {
                self.published.fetch_add(1, Ordering::Relaxed);
                true
            }
            Err(e) => {
                self.publish_failed.fetch_add(1, Ordering::Relaxed);
                tracing::warn!("ROS 2: publish on {topic} failed: {e}");
                false
            }
        }
    }

    /// Subscribe to a PointCloud2 topic.
    pub fn subscribe_pointcloud2(&self, topic: &str) -> Result<Subscription, Ros2Error> {
        let (reader, poll) = self.reader::<SampleIn>(topic, POINTCLOUD2)?;
        Ok(Subscription {
            reader,
            poll,
            events: mio1::Events::with_capacity(4),
            last_seq: HashMap::new(),
            stats: SubscriptionStats::default(),
        })
    }

    /// A keep-last-1 reader of `topic` (the node's QoS) and a poll it wakes when readable.
    fn reader<D>(
        &self,
        topic: &str,
        ty: MsgType,
    ) -> Result<(rustdds::no_key::SimpleDataReader<D, D>, mio1::Poll), Ros2Error>
    where
        D: 'static + rustdds::no_key::DeserializerAdapter<D>,
    {
        // The topic's QoS too: the receive cache takes its limits from the topic first.
        let q = reader_qos(self.config.qos == Qos::SensorData);
        let t = self.topic(topic, ty, &q)?;
        let mut reader = self
            .subscriber
            .create_simple_datareader_no_key::<D, D>(&t, Some(q))
            .map_err(|e| create(format!("a reader for {topic}"))(e.to_string()))?;
        let poll = mio1::Poll::new().map_err(|e| create("a poll")(e.to_string()))?;
        poll.registry()
            .register(&mut reader, mio1::Token(0), mio1::Interest::READABLE)
            .map_err(|e| create("a poll registration")(e.to_string()))?;
        Ok((reader, poll))
    }

    /// Wait, at most `max_wait` per topic, until every reliable subscriber has acknowledged
    /// what was published, so that the last results are not lost when the node leaves right
    /// after them (a 6 MB sample is still being sent and repaired when `publish` returns).
    /// Returns whether everything was acknowledged; what was not is logged, never fatal.
    pub fn flush(&self, max_wait: Duration) -> bool {
        if self.config.qos == Qos::SensorData {
            return true; // best effort: nothing is acknowledged
        }
        let writers = self.writers.lock().expect("writers lock");
        let mut all = true;
        for (topic, w) in writers.iter() {
            match w.wait_for_acknowledgments(max_wait) {
                Ok(true) => {}
                Ok(false) => {
                    all = false;
                    tracing::warn!(
                        "ROS 2: {topic}: not every subscriber acknowledged the last message within {max_wait:?}"
                    );
                }
                Err(e) => {
                    all = false;
                    tracing::warn!("ROS 2: {topic}: waiting for acknowledgments: {e:?}");
                }
            }
        }
        all
    }

    /// Messages published so far, and publishes that failed.
    pub fn published(&self) -> (u64, u64) {
        (
            self.published.load(Ordering::Relaxed),
            self.publish_failed.load(Ordering::Relaxed),
        )
    }
}

/// Wait on a reader's poll until it is readable, at most 50 ms at a time and never past
/// `deadline` (woken by the reader's notification; the bounded wait re-checks regardless).
/// `false` once the deadline has passed.
fn wait_readable(poll: &mut mio1::Poll, events: &mut mio1::Events, deadline: Instant) -> bool {
    let left = deadline.saturating_duration_since(Instant::now());
    if left.is_zero() {
        return false;
    }
    if let Err(e) = poll.poll(events, Some(left.min(Duration::from_millis(50))))
        && e.kind() != std::io::ErrorKind::Interrupted
    {
        tracing::warn!("ROS 2: poll: {e}");
        std::thread::sleep(left.min(Duration::from_millis(10)));
    }
    true
}

/// `/a/b/c` → (`/a/b`, `c`); `c` → (`/`, `c`).
fn split_name(name: &str) -> (&str, &str) {
    match name.rfind('/') {
        Some(0) => ("/", &name[1..]),
        Some(i) => (&name[..i], &name[i + 1..]),
        None => ("/", name),
    }
}

/// What a subscription saw.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SubscriptionStats {
    /// Samples taken (decoded or not).
    pub received: u64,
    /// Samples that did not decode.
    pub malformed: u64,
    /// Samples a writer sent that were never taken: replaced in the keep-last-1 reader while
    /// the node was busy, or lost (best effort), counted from sequence-number gaps.
    pub dropped: u64,
}

/// A PointCloud2 subscription; its reader keeps only the newest sample.
pub struct Subscription {
    reader: rustdds::no_key::SimpleDataReader<SampleIn, SampleIn>,
    poll: mio1::Poll,
    events: mio1::Events,
    last_seq: HashMap<GUID, i64>,
    stats: SubscriptionStats,
}

impl Subscription {
    /// The next sample, waiting at most `timeout`: `None` when none came, else the decoded
    /// message or why it does not decode, and when taking (and decoding) it started.
    pub fn next(
        &mut self,
        timeout: Duration,
    ) -> Option<(Result<PointCloud2, DecodeError>, Instant)> {
        let deadline = Instant::now() + timeout;
        loop {
            self.reader.drain_read_notifications();
            let started = Instant::now();
            match self.reader.try_take_one() {
                Ok(Some(change)) => {
                    let seq = i64::from(change.sequence_number);
                    if let Some(prev) = self.last_seq.insert(change.writer_guid, seq) {
                        self.stats.dropped += u64::try_from(seq - prev - 1).unwrap_or(0);
                    }
                    self.stats.received += 1;
                    let sample = change.into_value().0;
                    if sample.is_err() {
                        self.stats.malformed += 1;
                    }
                    return Some((sample, started));
                }
                Ok(None) => {}
                Err(e) => {
                    // The sample could not even be taken (e.g. an encoding other than CDR).
                    self.stats.received += 1;
                    self.stats.malformed += 1;
                    return Some((Err(DecodeError::Transport(format!("{e:?}"))), started));
                }
            }
            if !wait_readable(&mut self.poll, &mut self.events, deadline) {
                return None;
            }
        }
    }

    /// What it saw so far.
    pub fn stats(&self) -> SubscriptionStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ros_names_split_into_namespace_and_base() {
        assert_eq!(split_name("/gpsort"), ("/", "gpsort"));
        assert_eq!(split_name("/gpsort/labelled"), ("/gpsort", "labelled"));
        assert_eq!(
            split_name("/camera/depth_registered/points"),
            ("/camera/depth_registered", "points")
        );
        assert_eq!(split_name("points"), ("/", "points"));
    }

    #[test]
    fn dds_type_names_follow_ros2() {
        assert_eq!(
            POINTCLOUD2.dds_name(),
            "sensor_msgs::msg::dds_::PointCloud2_"
        );
        assert_eq!(
            MARKER_ARRAY.dds_name(),
            "visualization_msgs::msg::dds_::MarkerArray_"
        );
    }
}
