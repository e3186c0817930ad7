//! A streaming reader of ROS 1 bag files (format 2.0), as `rosbag` and `rosbags` write them.
//!
//! A bag is a sequence of records, each `header_len, header, data_len, data`, where the header
//! is a list of `name=value` fields with an `op` code. Messages (`op` 2) live inside chunks
//! (`op` 5, compressed with none, bz2 or lz4) together with the connection records (`op` 7)
//! that say which topic and type each connection id carries. The bag header (`op` 3) points at
//! an index section at the end that repeats every connection and, in the chunk infos (`op` 6),
//! counts the messages of each connection — enough to list topics without reading the data.
//! The format is documented on the ROS wiki ("Bags/Format/2.0").

use std::collections::HashMap;
use std::io::{BufReader, Read, Seek, SeekFrom};

pub(crate) const MAGIC: &[u8] = b"#ROSBAG V2.0\n";

const OP_MESSAGE: u8 = 0x02;
const OP_BAG_HEADER: u8 = 0x03;
const OP_CHUNK: u8 = 0x05;
const OP_CHUNK_INFO: u8 = 0x06;
const OP_CONNECTION: u8 = 0x07;

/// No record of a real bag is near this (chunks default to 768 KiB); a larger length is damage.
const MAX_RECORD: u64 = 1 << 31;

/// A connection: one publisher's topic and type.
#[derive(Clone, Debug)]
pub(crate) struct Connection {
    pub topic: String,
    pub type_name: String,
}

/// One message: which connection, when, and its ROS 1 serialized bytes.
pub(crate) struct RawMessage {
    pub conn: u32,
    pub time_ns: u64,
    pub data: Vec<u8>,
}

type Fields = HashMap<String, Vec<u8>>;

/// Why reading stopped, with the byte offset of the record at fault.
pub(crate) struct Damage {
    pub offset: u64,
    pub problem: String,
}

fn damage(offset: u64, problem: impl Into<String>) -> Damage {
    Damage {
        offset,
        problem: problem.into(),
    }
}

fn parse_fields(buf: &[u8], offset: u64) -> Result<Fields, Damage> {
    let mut out = HashMap::new();
    let mut pos = 0usize;
    while pos < buf.len() {
        let Some(len) = buf.get(pos..pos + 4) else {
            return Err(damage(offset, "record header field length cut short"));
        };
        let len = u32::from_le_bytes(len.try_into().expect("4 bytes")) as usize;
        pos += 4;
        let Some(field) = buf.get(pos..pos.saturating_add(len)) else {
            return Err(damage(offset, "record header field runs past the header"));
        };
        pos += len;
        let Some(eq) = field.iter().position(|&b| b == b'=') else {
            return Err(damage(offset, "record header field without `=`"));
        };
        out.insert(
            String::from_utf8_lossy(&field[..eq]).into_owned(),
            field[eq + 1..].to_vec(),
        );
    }
    Ok(out)
}

fn field_u32(f: &Fields, name: &str, offset: u64) -> Result<u32, Damage> {
    match f.get(name).map(Vec::as_slice) {
        Some(&[a, b, c, d]) => Ok(u32::from_le_bytes([a, b, c, d])),
        _ => Err(damage(
            offset,
            format!("record has no 4-byte `{name}` field"),
        )),
    }
}

fn field_u64(f: &Fields, name: &str, offset: u64) -> Result<u64, Damage> {
    match f.get(name) {
        Some(v) if v.len() == 8 => Ok(u64::from_le_bytes(v[..8].try_into().expect("8 bytes"))),
        _ => Err(damage(
            offset,
            format!("record has no 8-byte `{name}` field"),
        )),
    }
}

fn field_str(f: &Fields, name: &str) -> String {
    f.get(name)
        .map(|v| String::from_utf8_lossy(v).into_owned())
        .unwrap_or_default()
}

fn op_of(f: &Fields, offset: u64) -> Result<u8, Damage> {
    match f.get("op").map(Vec::as_slice) {
        Some(&[op]) => Ok(op),
        _ => Err(damage(offset, "record has no `op` field")),
    }
}

/// Reads one record from `r`: `Ok(None)` at a clean end of file.
fn read_record(r: &mut impl Read, offset: u64) -> Result<Option<(Fields, Vec<u8>)>, Damage> {
    let mut len = [0u8; 4];
    match read_full(r, &mut len) {
        Ok(0) => return Ok(None),
        Ok(4) => {}
        Ok(_) => return Err(damage(offset, "file ends inside a record length")),
        Err(e) => return Err(damage(offset, e.to_string())),
    }
    let header = read_block(r, u32::from_le_bytes(len) as u64, offset, "record header")?;
    let fields = parse_fields(&header, offset)?;
    match read_full(r, &mut len) {
        Ok(4) => {}
        Ok(_) => return Err(damage(offset, "file ends before the record's data length")),
        Err(e) => return Err(damage(offset, e.to_string())),
    }
    let data = read_block(r, u32::from_le_bytes(len) as u64, offset, "record data")?;
    Ok(Some((fields, data)))
}

fn read_block(r: &mut impl Read, len: u64, offset: u64, what: &str) -> Result<Vec<u8>, Damage> {
    if len > MAX_RECORD {
        return Err(damage(offset, format!("{what} claims {len} bytes")));
    }
    // Trust the length only up to 64 MiB in one allocation; beyond, grow as bytes arrive, so a
    // damaged length cannot allocate gigabytes for a short file.
    let mut buf = Vec::with_capacity(len.min(64 << 20) as usize);
    let got = r
        .take(len)
        .read_to_end(&mut buf)
        .map_err(|e| damage(offset, e.to_string()))?;
    if (got as u64) < len {
        return Err(damage(
            offset,
            format!("{what} truncated: {got} of {len} bytes present"),
        ));
    }
    Ok(buf)
}

fn read_full(r: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..])? {
            0 => break,
            k => n += k,
        }
    }
    Ok(n)
}

fn decompress(compression: &str, data: Vec<u8>, size: u32, offset: u64) -> Result<Vec<u8>, Damage> {
    let mut out = Vec::with_capacity((size as usize).min(64 << 20));
    let limit = size as u64 + 1;
    let res = match compression {
        "none" => return Ok(data),
        "bz2" => bzip2::read::BzDecoder::new(&data[..])
            .take(limit)
            .read_to_end(&mut out),
        "lz4" => lz4_flex::frame::FrameDecoder::new(&data[..])
            .take(limit)
            .read_to_end(&mut out),
        other => {
            return Err(damage(
                offset,
                format!("unknown chunk compression `{other}`"),
            ));
        }
    };
    res.map_err(|e| {
        damage(
            offset,
            format!("{compression} chunk does not decompress: {e}"),
        )
    })?;
    if out.len() != size as usize {
        return Err(damage(
            offset,
            format!(
                "{compression} chunk decompresses to {} bytes, its header says {size}",
                out.len()
            ),
        ));
    }
    Ok(out)
}

fn connection(fields: &Fields, data: &[u8], offset: u64) -> Result<(u32, Connection), Damage> {
    let id = field_u32(fields, "conn", offset)?;
    let inner = parse_fields(data, offset)?;
    let topic = match field_str(fields, "topic") {
        t if t.is_empty() => field_str(&inner, "topic"),
        t => t,
    };
    Ok((
        id,
        Connection {
            topic,
            type_name: field_str(&inner, "type"),
        },
    ))
}

/// What the index section says: the connections and how many messages each has.
pub(crate) struct Index {
    pub connections: HashMap<u32, Connection>,
    pub counts: HashMap<u32, u64>,
}

/// Read the bag's index section (connections and per-connection message counts) without
/// touching the chunks. `None` if the bag has no index (it was not closed properly).
pub(crate) fn read_index<R: Read + Seek>(r: &mut R) -> Result<Option<Index>, Damage> {
    r.seek(SeekFrom::Start(MAGIC.len() as u64))
        .map_err(|e| damage(0, e.to_string()))?;
    let offset = MAGIC.len() as u64;
    let Some((fields, _)) = read_record(r, offset)? else {
        return Err(damage(offset, "bag has no header record"));
    };
    if op_of(&fields, offset)? != OP_BAG_HEADER {
        return Err(damage(offset, "first record is not the bag header"));
    }
    let index_pos = field_u64(&fields, "index_pos", offset)?;
    if index_pos == 0 {
        return Ok(None);
    }
    r.seek(SeekFrom::Start(index_pos))
        .map_err(|e| damage(index_pos, e.to_string()))?;
    let mut r = BufReader::new(r);
    let mut index = Index {
        connections: HashMap::new(),
        counts: HashMap::new(),
    };
    while let Some((fields, data)) = read_record(&mut r, index_pos)? {
        match op_of(&fields, index_pos)? {
            OP_CONNECTION => {
                let (id, c) = connection(&fields, &data, index_pos)?;
                index.connections.insert(id, c);
            }
            OP_CHUNK_INFO => {
                for pair in data.chunks_exact(8) {
                    let conn = u32::from_le_bytes(pair[..4].try_into().expect("4 bytes"));
                    let n = u32::from_le_bytes(pair[4..].try_into().expect("4 bytes"));
                    *index.counts.entry(conn).or_default() += n as u64;
                }
            }
            _ => {}
        }
    }
    Ok(Some(index))
}

/// Streams the messages of a bag in file order, learning connections as it meets them.
pub(crate) struct MessageStream<R> {
    reader: R,
    offset: u64,
    /// Records of the chunk being read, and where the next one starts in it.
    chunk: Option<(Vec<u8>, usize, u64)>,
    pub connections: HashMap<u32, Connection>,
    done: bool,
}

impl<R: Read> MessageStream<R> {
    /// `reader` must be positioned just after the magic.
    pub fn new(reader: R) -> Self {
        MessageStream {
            reader,
            offset: MAGIC.len() as u64,
            chunk: None,
            connections: HashMap::new(),
            done: false,
        }
    }

    /// Bytes of the file consumed so far.
    pub fn offset(&self) -> u64 {
        self.offset
    }

    fn next_in_chunk(&mut self) -> Result<Option<RawMessage>, Damage> {
        while let Some((buf, pos, at)) = &mut self.chunk {
            if *pos >= buf.len() {
                self.chunk = None;
                break;
            }
            let mut slice = &buf[*pos..];
            let before = slice.len();
            let Some((fields, data)) = read_record(&mut slice, *at)? else {
                self.chunk = None;
                break;
            };
            *pos += before - slice.len();
            let at = *at;
            match op_of(&fields, at)? {
                OP_CONNECTION => {
                    let (id, c) = connection(&fields, &data, at)?;
                    self.connections.insert(id, c);
                }
                OP_MESSAGE => {
                    let conn = field_u32(&fields, "conn", at)?;
                    let time = field_u64(&fields, "time", at)?;
                    let (sec, nsec) = (time & 0xffff_ffff, time >> 32);
                    return Ok(Some(RawMessage {
                        conn,
                        time_ns: sec * 1_000_000_000 + nsec,
                        data,
                    }));
                }
                _ => {}
            }
        }
        Ok(None)
    }

    /// The next message, `Ok(None)` at the end of the data.
    pub fn next_message(&mut self) -> Result<Option<RawMessage>, Damage> {
        if self.done {
            return Ok(None);
        }
        let res = self.advance();
        if !matches!(res, Ok(Some(_))) {
            self.done = true;
        }
        res
    }

    fn advance(&mut self) -> Result<Option<RawMessage>, Damage> {
        loop {
            if let Some(m) = self.next_in_chunk()? {
                return Ok(Some(m));
            }
            let at = self.offset;
            let mut counted = CountingReader {
                inner: &mut self.reader,
                n: 0,
            };
            let rec = read_record(&mut counted, at);
            self.offset += counted.n;
            let Some((fields, data)) = rec? else {
                return Ok(None);
            };
            match op_of(&fields, at)? {
                OP_CHUNK => {
                    let compression = field_str(&fields, "compression");
                    let size = field_u32(&fields, "size", at)?;
                    let raw = decompress(&compression, data, size, at)?;
                    self.chunk = Some((raw, 0, at));
                }
                OP_CONNECTION => {
                    let (id, c) = connection(&fields, &data, at)?;
                    self.connections.insert(id, c);
                }
                // Index data, chunk infos: the index section, nothing more to stream... but a
                // bag may still hold chunks after an index record, so keep reading.
                _ => {}
            }
        }
    }
}

struct CountingReader<'a, R> {
    inner: &'a mut R,
    n: u64,
}

impl<R: Read> Read for CountingReader<'_, R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let k = self.inner.read(buf)?;
        self.n += k as u64;
        Ok(k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(name: &str, value: &[u8]) -> Vec<u8> {
        let mut v = ((name.len() + 1 + value.len()) as u32)
            .to_le_bytes()
            .to_vec();
        v.extend_from_slice(name.as_bytes());
        v.push(b'=');
        v.extend_from_slice(value);
        v
    }

    fn record(fields: &[Vec<u8>], data: &[u8]) -> Vec<u8> {
        let header: Vec<u8> = fields.concat();
        let mut v = (header.len() as u32).to_le_bytes().to_vec();
        v.extend(header);
        v.extend((data.len() as u32).to_le_bytes());
        v.extend_from_slice(data);
        v
    }

    /// A minimal unindexed bag: header, one chunk with a connection and two messages.
    fn tiny_bag(compression: &str) -> Vec<u8> {
        let conn_data = [field("topic", b"/t"), field("type", b"std_msgs/String")].concat();
        let mut chunk = record(
            &[
                field("op", &[OP_CONNECTION]),
                field("conn", &0u32.to_le_bytes()),
            ],
            &conn_data,
        );
        for (i, payload) in [b"hello".as_slice(), b"world!"].iter().enumerate() {
            let time = (i as u64 + 1) | (5u64 << 32);
            chunk.extend(record(
                &[
                    field("op", &[OP_MESSAGE]),
                    field("conn", &0u32.to_le_bytes()),
                    field("time", &time.to_le_bytes()),
                ],
                payload,
            ));
        }
        let size = chunk.len() as u32;
        let stored = match compression {
            "lz4" => {
                let mut enc = lz4_flex::frame::FrameEncoder::new(Vec::new());
                std::io::Write::write_all(&mut enc, &chunk).unwrap();
                enc.finish().unwrap()
            }
            _ => chunk,
        };
        let mut bag = MAGIC.to_vec();
        bag.extend(record(
            &[
                field("op", &[OP_BAG_HEADER]),
                field("index_pos", &0u64.to_le_bytes()),
            ],
            &[b' '; 16],
        ));
        bag.extend(record(
            &[
                field("op", &[OP_CHUNK]),
                field("compression", compression.as_bytes()),
                field("size", &size.to_le_bytes()),
            ],
            &stored,
        ));
        bag
    }

    fn read_all(bag: &[u8]) -> Result<Vec<RawMessage>, Damage> {
        let mut s = MessageStream::new(&bag[MAGIC.len()..]);
        let mut out = Vec::new();
        while let Some(m) = s.next_message()? {
            out.push(m);
        }
        assert_eq!(s.connections[&0].topic, "/t");
        Ok(out)
    }

    #[test]
    fn reads_plain_and_lz4_chunks() {
        for c in ["none", "lz4"] {
            let msgs = read_all(&tiny_bag(c)).unwrap_or_else(|d| panic!("{c}: {}", d.problem));
            assert_eq!(msgs.len(), 2);
            assert_eq!(msgs[1].data, b"world!");
            assert_eq!(msgs[0].time_ns, 1_000_000_000 + 5);
        }
    }

    #[test]
    fn a_truncated_chunk_is_damage_not_a_panic() {
        let bag = tiny_bag("none");
        for cut in [bag.len() - 1, bag.len() - 30, MAGIC.len() + 30] {
            let mut s = MessageStream::new(&bag[MAGIC.len()..cut]);
            let mut res = Ok(None);
            for _ in 0..4 {
                res = s.next_message();
                if !matches!(res, Ok(Some(_))) {
                    break;
                }
            }
            let err = res.err().expect("truncation must be reported");
            assert!(err.problem.contains("truncated"), "{}", err.problem);
        }
        // A damaged lz4 frame (its magic overwritten) is reported, not read as garbage.
        let mut bad = tiny_bag("lz4");
        let magic = bad
            .windows(4)
            .position(|w| w == [0x04, 0x22, 0x4d, 0x18])
            .expect("lz4 frame magic");
        bad[magic] ^= 0xff;
        let mut s = MessageStream::new(&bad[MAGIC.len()..]);
        let err = s.next_message().err().expect("bad frame must be reported");
        assert!(err.problem.contains("lz4"), "{}", err.problem);
    }
}
