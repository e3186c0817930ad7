//! A ROS 1 node without a ROS install: the master and slave XML-RPC APIs and TCPROS
//! transport, enough to subscribe to one topic and publish others (see the ROS wiki's
//! "ROS/Master_API", "ROS/Slave_API" and "ROS/TCPROS").
//!
//! Every connection lives on its own thread and every failure on it — a publisher that sends
//! garbage, a subscriber that disappears, an XML-RPC request that is not XML-RPC — is logged
//! and ends that connection only; the node keeps running. Received messages go into a
//! one-slot mailbox: when processing is slower than the sensor, the newest frame wins and
//! the dropped ones are counted, so latency never grows without bound.

pub mod tcpros;
pub mod xmlrpc;

use std::collections::{HashMap, HashSet};
use std::io::{BufReader, Write};
use std::net::{Shutdown, TcpListener, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread;
use std::time::Duration;

use xmlrpc::{RpcError, Value};

/// Largest message accepted from a publisher (a 1280×1024 cloud with 32-byte points is 42 MB).
pub const MESSAGE_LIMIT: u32 = 256 << 20;

const RPC_TIMEOUT: Duration = Duration::from_secs(5);

/// Why the node could not start or talk to the master.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// A socket could not be opened.
    #[error("cannot listen on {what}: {source}")]
    Listen {
        /// Which server.
        what: &'static str,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The master refused or could not be reached.
    #[error("ROS master at {uri}: {source}")]
    Master {
        /// The master URI.
        uri: String,
        /// Why.
        #[source]
        source: RpcError,
    },
}

/// How to reach the master and how others reach this node.
#[derive(Clone, Debug)]
pub struct NodeConfig {
    /// `ROS_MASTER_URI`, e.g. `http://127.0.0.1:11311/`.
    pub master_uri: String,
    /// Node name, e.g. `/gpsort`.
    pub name: String,
    /// Host name or address others use to connect back (`ROS_HOSTNAME` / `ROS_IP`).
    pub host: String,
    /// Address the node's servers bind to.
    pub bind: String,
}

impl NodeConfig {
    /// From the environment as ROS tools read it: `ROS_MASTER_URI` (default
    /// `http://127.0.0.1:11311/`), `ROS_HOSTNAME` or `ROS_IP` (default `127.0.0.1`); the servers
    /// bind to that host.
    pub fn from_env(name: &str) -> Self {
        let master_uri =
            std::env::var("ROS_MASTER_URI").unwrap_or_else(|_| "http://127.0.0.1:11311/".into());
        let host = std::env::var("ROS_HOSTNAME")
            .or_else(|_| std::env::var("ROS_IP"))
            .unwrap_or_else(|_| "127.0.0.1".into());
        NodeConfig {
            master_uri,
            name: name.to_owned(),
            bind: host.clone(),
            host,
        }
    }
}

/// A topic type: name, MD5 and definition, as the connection header carries them.
#[derive(Clone, Debug)]
pub struct MsgType {
    /// e.g. `sensor_msgs/PointCloud2`.
    pub name: &'static str,
    /// MD5 of the definition.
    pub md5: &'static str,
    /// The full definition text (may be empty).
    pub definition: &'static str,
}

struct Publication {
    ty: MsgType,
    conns: Vec<TcpStream>,
}

/// The newest received message and how many were overwritten unread.
#[derive(Default)]
struct Mailbox {
    slot: Mutex<Option<Vec<u8>>>,
    ready: Condvar,
    dropped: AtomicU64,
    received: AtomicU64,
}

struct Subscription {
    topic: String,
    ty: MsgType,
    mailbox: Arc<Mailbox>,
    connected: Mutex<HashSet<String>>,
}

struct Shared {
    config: NodeConfig,
    api_uri: String,
    tcp_port: u16,
    publications: Mutex<HashMap<String, Publication>>,
    subscription: Mutex<Option<Arc<Subscription>>>,
    stop: AtomicBool,
    /// Connection failures of any kind (bad headers, garbage messages, dropped peers).
    errors: AtomicU64,
}

/// A running node. Dropping it unregisters from the master and stops its servers.
pub struct Node {
    shared: Arc<Shared>,
}

/// Counters for monitoring.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Messages received on the subscription.
    pub received: u64,
    /// Messages overwritten before they were taken.
    pub dropped: u64,
    /// Connection-level failures survived.
    pub errors: u64,
}

impl Node {
    /// Start the XML-RPC and TCPROS servers on ephemeral ports. Nothing is registered yet.
    pub fn start(config: NodeConfig) -> Result<Node, NodeError> {
        let api =
            TcpListener::bind((config.bind.as_str(), 0)).map_err(|source| NodeError::Listen {
                what: "XML-RPC",
                source,
            })?;
        let tcp =
            TcpListener::bind((config.bind.as_str(), 0)).map_err(|source| NodeError::Listen {
                what: "TCPROS",
                source,
            })?;
        let api_port = api
            .local_addr()
            .map_err(|source| NodeError::Listen {
                what: "XML-RPC",
                source,
            })?
            .port();
        let tcp_port = tcp
            .local_addr()
            .map_err(|source| NodeError::Listen {
                what: "TCPROS",
                source,
            })?
            .port();
        let shared = Arc::new(Shared {
            api_uri: format!("http://{}:{api_port}/", config.host),
            config,
            tcp_port,
            publications: Mutex::new(HashMap::new()),
            subscription: Mutex::new(None),
            stop: AtomicBool::new(false),
            errors: AtomicU64::new(0),
        });
        let s = shared.clone();
        thread::spawn(move || serve_api(api, s));
        let s = shared.clone();
        thread::spawn(move || serve_tcpros(tcp, s));
        tracing::info!("ROS 1 node {} at {}", shared.config.name, shared.api_uri);
        Ok(Node { shared })
    }

    /// Port of the node's XML-RPC (slave API) server.
    pub fn api_port(&self) -> u16 {
        parse_port(&self.shared.api_uri).unwrap_or(0)
    }

    /// Port of the node's TCPROS server.
    pub fn tcpros_port(&self) -> u16 {
        self.shared.tcp_port
    }

    /// This node's slave API URI.
    pub fn api_uri(&self) -> &str {
        &self.shared.api_uri
    }

    fn master(&self, method: &str, params: &[Value]) -> Result<Value, NodeError> {
        let uri = &self.shared.config.master_uri;
        xmlrpc::call(uri, method, params, RPC_TIMEOUT)
            .and_then(|v| xmlrpc::ros_result(v, method))
            .map_err(|source| NodeError::Master {
                uri: uri.clone(),
                source,
            })
    }

    /// Advertise a topic with the master.
    pub fn advertise(&self, topic: &str, ty: MsgType) -> Result<(), NodeError> {
        self.shared.publications.lock().expect("lock").insert(
            topic.to_owned(),
            Publication {
                ty: ty.clone(),
                conns: Vec::new(),
            },
        );
        let c = &self.shared.config;
        self.master(
            "registerPublisher",
            &[
                c.name.as_str().into(),
                topic.into(),
                ty.name.into(),
                self.shared.api_uri.as_str().into(),
            ],
        )?;
        Ok(())
    }

    /// Send a serialized message to every subscriber of `topic`; returns how many got it.
    pub fn publish(&self, topic: &str, msg: &[u8]) -> usize {
        let mut pubs = self.shared.publications.lock().expect("lock");
        let Some(p) = pubs.get_mut(topic) else {
            return 0;
        };
        p.conns.retain_mut(|s| match tcpros::write_message(s, msg) {
            Ok(()) => true,
            Err(e) => {
                tracing::info!("subscriber of {topic} gone: {e}");
                false
            }
        });
        p.conns.len()
    }

    /// Number of subscribers connected to `topic`.
    pub fn subscribers(&self, topic: &str) -> usize {
        self.shared
            .publications
            .lock()
            .expect("lock")
            .get(topic)
            .map_or(0, |p| p.conns.len())
    }

    /// Subscribe to `topic` (one subscription per node) and connect to its publishers, now and
    /// as they appear.
    pub fn subscribe(&self, topic: &str, ty: MsgType) -> Result<(), NodeError> {
        let sub = Arc::new(Subscription {
            topic: topic.to_owned(),
            ty: ty.clone(),
            mailbox: Arc::new(Mailbox::default()),
            connected: Mutex::new(HashSet::new()),
        });
        *self.shared.subscription.lock().expect("lock") = Some(sub);
        let c = &self.shared.config;
        let pubs = self.master(
            "registerSubscriber",
            &[
                c.name.as_str().into(),
                topic.into(),
                ty.name.into(),
                self.shared.api_uri.as_str().into(),
            ],
        )?;
        connect_publishers(&self.shared, &pubs);
        Ok(())
    }

    /// The next received message, waiting at most `timeout`; `None` on time-out or shutdown.
    pub fn next_message(&self, timeout: Duration) -> Option<Vec<u8>> {
        let sub = self.shared.subscription.lock().expect("lock").clone()?;
        let mb = &sub.mailbox;
        let slot = mb.slot.lock().expect("lock");
        let (mut slot, _) = mb
            .ready
            .wait_timeout_while(slot, timeout, |s| {
                s.is_none() && !self.shared.stop.load(Ordering::Relaxed)
            })
            .expect("lock");
        slot.take()
    }

    /// Counters.
    pub fn stats(&self) -> Stats {
        let sub = self.shared.subscription.lock().expect("lock").clone();
        Stats {
            received: sub
                .as_ref()
                .map_or(0, |s| s.mailbox.received.load(Ordering::Relaxed)),
            dropped: sub
                .as_ref()
                .map_or(0, |s| s.mailbox.dropped.load(Ordering::Relaxed)),
            errors: self.shared.errors.load(Ordering::Relaxed),
        }
    }

    /// True once the master (or anyone) asked the node to shut down.
    pub fn stopped(&self) -> bool {
        self.shared.stop.load(Ordering::Relaxed)
    }

    /// A flag that stops the node when set (for Ctrl-C handlers and tests).
    pub fn request_stop(&self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(sub) = self.shared.subscription.lock().expect("lock").as_ref() {
            sub.mailbox.ready.notify_all();
        }
    }
}

impl Drop for Node {
    fn drop(&mut self) {
        let c = self.shared.config.clone();
        let api = self.shared.api_uri.clone();
        let topics: Vec<String> = self
            .shared
            .publications
            .lock()
            .expect("lock")
            .keys()
            .cloned()
            .collect();
        for t in topics {
            let _ = xmlrpc::call(
                &c.master_uri,
                "unregisterPublisher",
                &[
                    c.name.as_str().into(),
                    t.as_str().into(),
                    api.as_str().into(),
                ],
                RPC_TIMEOUT,
            );
        }
        if let Some(sub) = self.shared.subscription.lock().expect("lock").as_ref() {
            let _ = xmlrpc::call(
                &c.master_uri,
                "unregisterSubscriber",
                &[
                    c.name.as_str().into(),
                    sub.topic.as_str().into(),
                    api.as_str().into(),
                ],
                RPC_TIMEOUT,
            );
        }
        self.shared.stop.store(true, Ordering::Relaxed);
        // Wake the accept loops so they see the flag.
        for port in [parse_port(&api), Some(self.shared.tcp_port)]
            .into_iter()
            .flatten()
        {
            let _ = TcpStream::connect((c.bind.as_str(), port));
        }
    }
}

fn parse_port(uri: &str) -> Option<u16> {
    xmlrpc::parse_uri(uri).map(|(_, p)| p)
}

fn connect_publishers(shared: &Arc<Shared>, uris: &Value) {
    let Some(sub) = shared.subscription.lock().expect("lock").clone() else {
        return;
    };
    for uri in uris
        .as_array()
        .unwrap_or(&[])
        .iter()
        .filter_map(Value::as_str)
    {
        if uri == shared.api_uri || !sub.connected.lock().expect("lock").insert(uri.to_owned()) {
            continue;
        }
        let (shared, sub, uri) = (shared.clone(), sub.clone(), uri.to_owned());
        thread::spawn(move || {
            if let Err(e) = receive_from(&shared, &sub, &uri)
                && !shared.stop.load(Ordering::Relaxed)
            {
                shared.errors.fetch_add(1, Ordering::Relaxed);
                tracing::warn!("publisher {uri} of {}: {e}", sub.topic);
            }
            sub.connected.lock().expect("lock").remove(&uri);
        });
    }
}

/// Negotiate with one publisher and pump its messages into the mailbox until it goes away.
fn receive_from(shared: &Shared, sub: &Subscription, uri: &str) -> Result<(), String> {
    let c = &shared.config;
    let reply = xmlrpc::call(
        uri,
        "requestTopic",
        &[
            c.name.as_str().into(),
            sub.topic.as_str().into(),
            Value::Array(vec![Value::Array(vec!["TCPROS".into()])]),
        ],
        RPC_TIMEOUT,
    )
    .and_then(|v| xmlrpc::ros_result(v, "requestTopic"))
    .map_err(|e| e.to_string())?;
    let proto = reply.as_array().unwrap_or(&[]);
    let (Some("TCPROS"), Some(host), Some(port)) = (
        proto.first().and_then(Value::as_str),
        proto.get(1).and_then(Value::as_str),
        proto.get(2).and_then(Value::as_int),
    ) else {
        return Err(format!(
            "requestTopic answered {reply:?}, not TCPROS host port"
        ));
    };
    let addr = (host, port as u16)
        .to_socket_addrs()
        .map_err(|e| e.to_string())?
        .next()
        .ok_or("no address")?;
    let mut s = TcpStream::connect_timeout(&addr, RPC_TIMEOUT).map_err(|e| e.to_string())?;
    s.set_nodelay(true).ok();
    tcpros::write_header(
        &mut s,
        &[
            ("callerid", &c.name),
            ("topic", &sub.topic),
            ("md5sum", sub.ty.md5),
            ("type", sub.ty.name),
            ("tcp_nodelay", "1"),
        ],
    )
    .map_err(|e| e.to_string())?;
    let mut r = BufReader::with_capacity(1 << 20, s);
    s_header_ok(&tcpros::read_header(&mut r).map_err(|e| format!("bad connection header: {e}"))?)?;
    tracing::info!("receiving {} from {uri}", sub.topic);
    loop {
        if shared.stop.load(Ordering::Relaxed) {
            return Ok(());
        }
        let msg = match tcpros::read_message(&mut r, MESSAGE_LIMIT) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(()),
            Err(e) => return Err(e.to_string()),
        };
        let mb = &sub.mailbox;
        mb.received.fetch_add(1, Ordering::Relaxed);
        let mut slot = mb.slot.lock().expect("lock");
        if slot.replace(msg).is_some() {
            mb.dropped.fetch_add(1, Ordering::Relaxed);
        }
        mb.ready.notify_one();
    }
}

fn s_header_ok(h: &HashMap<String, String>) -> Result<(), String> {
    match h.get("error") {
        Some(e) => Err(format!("publisher refused: {e}")),
        None => Ok(()),
    }
}

fn serve_api(listener: TcpListener, shared: Arc<Shared>) {
    for stream in listener.incoming() {
        if shared.stop.load(Ordering::Relaxed) {
            return;
        }
        let Ok(stream) = stream else { continue };
        let shared = shared.clone();
        thread::spawn(move || {
            if let Err(e) = answer_api(stream, &shared) {
                shared.errors.fetch_add(1, Ordering::Relaxed);
                tracing::warn!("XML-RPC request: {e}");
            }
        });
    }
}

fn answer_api(mut stream: TcpStream, shared: &Arc<Shared>) -> Result<(), RpcError> {
    stream.set_read_timeout(Some(RPC_TIMEOUT))?;
    stream.set_write_timeout(Some(RPC_TIMEOUT))?;
    let (_, body) = match xmlrpc::read_http(&mut stream) {
        Ok(m) => m,
        Err(e) => {
            let _ = xmlrpc::write_http_response(&mut stream, &xmlrpc::fault_xml(&e.to_string()));
            return Err(e);
        }
    };
    let xml = match xmlrpc::parse_call(&body) {
        Ok((method, params)) => match dispatch(shared, &method, &params) {
            Some(v) => xmlrpc::response_xml(&v),
            None => xmlrpc::fault_xml(&format!("unknown method {method}")),
        },
        Err(e) => {
            let _ = xmlrpc::write_http_response(&mut stream, &xmlrpc::fault_xml(&e.to_string()));
            return Err(e);
        }
    };
    xmlrpc::write_http_response(&mut stream, &xml)?;
    let _ = stream.shutdown(Shutdown::Both);
    Ok(())
}

fn ok(v: Value) -> Value {
    Value::Array(vec![Value::Int(1), "".into(), v])
}

fn dispatch(shared: &Arc<Shared>, method: &str, params: &[Value]) -> Option<Value> {
    let str_at = |i: usize| params.get(i).and_then(Value::as_str).unwrap_or("");
    Some(match method {
        "requestTopic" => {
            let topic = str_at(1);
            if shared
                .publications
                .lock()
                .expect("lock")
                .contains_key(topic)
            {
                ok(Value::Array(vec![
                    "TCPROS".into(),
                    shared.config.host.as_str().into(),
                    Value::Int(shared.tcp_port as i32),
                ]))
            } else {
                Value::Array(vec![
                    Value::Int(-1),
                    format!("not a publisher of {topic}").as_str().into(),
                    Value::Array(vec![]),
                ])
            }
        }
        "publisherUpdate" => {
            let sub = shared.subscription.lock().expect("lock").clone();
            if let (Some(sub), Some(uris)) = (sub, params.get(2))
                && sub.topic == str_at(1)
            {
                connect_publishers(shared, uris);
            }
            ok(Value::Int(0))
        }
        "getPid" => ok(Value::Int(std::process::id() as i32)),
        "getMasterUri" => ok(shared.config.master_uri.as_str().into()),
        "getBusStats" | "getBusInfo" => ok(Value::Array(vec![])),
        "getSubscriptions" => {
            let sub = shared.subscription.lock().expect("lock").clone();
            ok(Value::Array(
                sub.iter()
                    .map(|s| Value::Array(vec![s.topic.as_str().into(), s.ty.name.into()]))
                    .collect(),
            ))
        }
        "getPublications" => {
            let pubs = shared.publications.lock().expect("lock");
            ok(Value::Array(
                pubs.iter()
                    .map(|(t, p)| Value::Array(vec![t.as_str().into(), p.ty.name.into()]))
                    .collect(),
            ))
        }
        "paramUpdate" => ok(Value::Int(0)),
        "shutdown" => {
            tracing::warn!("shutdown requested: {}", str_at(1));
            shared.stop.store(true, Ordering::Relaxed);
            if let Some(sub) = shared.subscription.lock().expect("lock").as_ref() {
                sub.mailbox.ready.notify_all();
            }
            ok(Value::Int(0))
        }
        _ => return None,
    })
}

fn serve_tcpros(listener: TcpListener, shared: Arc<Shared>) {
    for stream in listener.incoming() {
        if shared.stop.load(Ordering::Relaxed) {
            return;
        }
        let Ok(stream) = stream else { continue };
        let shared = shared.clone();
        thread::spawn(move || {
            if let Err(e) = accept_subscriber(stream, &shared) {
                shared.errors.fetch_add(1, Ordering::Relaxed);
                tracing::warn!("TCPROS connection: {e}");
            }
        });
    }
}

/// Handshake with a subscriber and hand its stream to the publication.
fn accept_subscriber(mut s: TcpStream, shared: &Shared) -> Result<(), String> {
    s.set_read_timeout(Some(RPC_TIMEOUT)).ok();
    s.set_write_timeout(Some(Duration::from_secs(2))).ok();
    let h = tcpros::read_header(&mut s).map_err(|e| format!("bad connection header: {e}"))?;
    let topic = h.get("topic").cloned().unwrap_or_default();
    let mut pubs = shared.publications.lock().expect("lock");
    let refuse = |s: &mut TcpStream, why: String| {
        let _ = tcpros::write_header(s, &[("error", &why)]);
        Err(why)
    };
    let Some(p) = pubs.get_mut(&topic) else {
        drop(pubs);
        return refuse(
            &mut s,
            format!("{} does not publish {topic:?}", shared.config.name),
        );
    };
    let md5 = h.get("md5sum").map(String::as_str).unwrap_or("");
    if md5 != "*" && md5 != p.ty.md5 {
        let why = format!(
            "md5sum mismatch on {topic}: subscriber {md5}, publisher {}",
            p.ty.md5
        );
        drop(pubs);
        return refuse(&mut s, why);
    }
    tcpros::write_header(
        &mut s,
        &[
            ("callerid", &shared.config.name),
            ("topic", &topic),
            ("md5sum", p.ty.md5),
            ("type", p.ty.name),
            ("message_definition", p.ty.definition),
            ("latching", "0"),
        ],
    )
    .map_err(|e| e.to_string())?;
    if h.get("probe").map(String::as_str) == Some("1") {
        return Ok(());
    }
    if h.get("tcp_nodelay").map(String::as_str) == Some("1") {
        s.set_nodelay(true).ok();
    }
    s.flush().ok();
    tracing::info!(
        "subscriber {} connected to {topic}",
        h.get("callerid").map_or("?", |c| c.as_str())
    );
    p.conns.push(s);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read;

    /// Answer XML-RPC calls on `l` with `answer(method, params)` until the test ends.
    fn fake_rpc(l: TcpListener, answer: impl Fn(&str, &[Value]) -> Value + Send + 'static) {
        thread::spawn(move || {
            for s in l.incoming() {
                let Ok(mut s) = s else { continue };
                let Ok((_, body)) = xmlrpc::read_http(&mut s) else {
                    continue;
                };
                let Ok((m, p)) = xmlrpc::parse_call(&body) else {
                    continue;
                };
                let _ = xmlrpc::write_http_response(&mut s, &xmlrpc::response_xml(&answer(&m, &p)));
            }
        });
    }

    /// A publisher: XML-RPC `requestTopic` pointing at a TCPROS socket that, after a proper
    /// handshake, sends `payload` raw.
    fn fake_publisher(payload: Vec<u8>) -> String {
        let tcp = TcpListener::bind("127.0.0.1:0").unwrap();
        let port = tcp.local_addr().unwrap().port() as i32;
        thread::spawn(move || {
            let (mut s, _) = tcp.accept().unwrap();
            tcpros::read_header(&mut s).unwrap();
            tcpros::write_header(
                &mut s,
                &[
                    ("md5sum", POINTCLOUD2_MD5),
                    ("type", "sensor_msgs/PointCloud2"),
                ],
            )
            .unwrap();
            s.write_all(&payload).unwrap();
            // Keep the socket open until the node hangs up.
            let _ = s.read(&mut [0u8; 1]);
        });
        let api = TcpListener::bind("127.0.0.1:0").unwrap();
        let uri = format!("http://127.0.0.1:{}/", api.local_addr().unwrap().port());
        fake_rpc(api, move |_, _| {
            ok(Value::Array(vec![
                "TCPROS".into(),
                "127.0.0.1".into(),
                Value::Int(port),
            ]))
        });
        uri
    }

    const POINTCLOUD2_MD5: &str = crate::codec::ROS1_MD5;

    #[test]
    fn a_publisher_sending_garbage_is_dropped_and_the_next_one_is_heard() {
        let garbage = fake_publisher(b"\xff\xff\xff\xffnonsense".to_vec());
        let master = TcpListener::bind("127.0.0.1:0").unwrap();
        let master_uri = format!("http://127.0.0.1:{}/", master.local_addr().unwrap().port());
        let first = garbage.clone();
        fake_rpc(master, move |m, _| match m {
            "registerSubscriber" => ok(Value::Array(vec![first.as_str().into()])),
            _ => ok(Value::Int(0)),
        });
        let node = Node::start(NodeConfig {
            master_uri,
            name: "/gpsort_test".into(),
            host: "127.0.0.1".into(),
            bind: "127.0.0.1".into(),
        })
        .unwrap();
        let ty = MsgType {
            name: "sensor_msgs/PointCloud2",
            md5: POINTCLOUD2_MD5,
            definition: "",
        };
        node.subscribe("/points", ty).unwrap();
        let t = std::time::Instant::now();
        while node.stats().errors == 0 {
            assert!(
                t.elapsed() < Duration::from_secs(10),
                "garbage never noticed"
            );
            thread::sleep(Duration::from_millis(20));
        }
        // The master announces a second, well-behaved publisher; its message gets through.
        let mut good = Vec::new();
        tcpros::write_message(&mut good, b"hello").unwrap();
        let second = fake_publisher(good);
        let reply = xmlrpc::call(
            node.api_uri(),
            "publisherUpdate",
            &[
                "/master".into(),
                "/points".into(),
                Value::Array(vec![second.as_str().into()]),
            ],
            RPC_TIMEOUT,
        )
        .unwrap();
        assert_eq!(reply.as_array().and_then(|a| a[0].as_int()), Some(1));
        assert_eq!(
            node.next_message(Duration::from_secs(10)).as_deref(),
            Some(&b"hello"[..])
        );
        assert_eq!(node.stats().received, 1);
        // Unknown methods and junk are answered with faults, not silence or a crash.
        assert!(matches!(
            xmlrpc::call(node.api_uri(), "noSuchMethod", &[], RPC_TIMEOUT),
            Err(RpcError::Fault(_))
        ));
        node.request_stop();
    }
}
