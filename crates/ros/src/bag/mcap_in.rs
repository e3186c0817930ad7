//! MCAP input through the `mcap` crate's streaming (sans-io) readers: the summary for the topic
//! list, the message reader for the data, both fed from a plain file so nothing is mapped or
//! loaded whole.

use std::collections::HashMap;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use mcap::sans_io::linear_reader::LinearReaderOptions;
use mcap::sans_io::message_reader::{MessageReadEvent, MessageReader};
use mcap::sans_io::summary_reader::{SummaryReadEvent, SummaryReader};

use super::TopicInfo;
use crate::BagError;

pub(crate) const MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// No record of a point-cloud recording comes near this; larger is damage, refused before the
/// reader tries to buffer it.
const RECORD_LIMIT: usize = 1 << 30;

fn io_err(path: &Path, source: std::io::Error) -> BagError {
    BagError::Io {
        path: path.to_owned(),
        source,
    }
}

fn mcap_err(path: &Path, offset: u64, e: mcap::McapError) -> BagError {
    BagError::Damaged {
        path: path.to_owned(),
        offset,
        problem: e.to_string(),
    }
}

/// The topics from the summary section; without a summary (the writer never finished), from a
/// full read of the messages.
pub(crate) fn topics(path: &Path) -> Result<Vec<TopicInfo>, BagError> {
    let mut f = File::open(path).map_err(|e| io_err(path, e))?;
    let mut reader = SummaryReader::new();
    let mut failed = false;
    while let Some(event) = reader.next_event() {
        match event {
            Ok(SummaryReadEvent::ReadRequest(n)) => {
                let got = f.read(reader.insert(n)).map_err(|e| io_err(path, e))?;
                reader.notify_read(got);
            }
            Ok(SummaryReadEvent::SeekRequest(to)) => {
                let at = f.seek(to).map_err(|e| io_err(path, e))?;
                reader.notify_seeked(at);
            }
            Err(e) => {
                tracing::warn!(
                    "{}: summary unreadable ({e}); scanning the file",
                    path.display()
                );
                failed = true;
                break;
            }
        }
    }
    let summary = if failed { None } else { reader.finish() };
    match summary {
        Some(s) if !s.channels.is_empty() => {
            let counts = s.stats.as_ref().map(|st| &st.channel_message_counts);
            Ok(s.channels
                .values()
                .map(|c| TopicInfo {
                    name: c.topic.clone(),
                    type_name: c
                        .schema
                        .as_ref()
                        .map(|s| s.name.clone())
                        .unwrap_or_default(),
                    messages: counts.map(|m| m.get(&c.id).copied().unwrap_or(0)),
                })
                .collect())
        }
        _ => scan_topics(path),
    }
}

fn scan_topics(path: &Path) -> Result<Vec<TopicInfo>, BagError> {
    let f = File::open(path).map_err(|e| io_err(path, e))?;
    let mut s = Stream::new(f);
    let mut topics: HashMap<String, TopicInfo> = HashMap::new();
    loop {
        match s.next(path) {
            Ok(Some(m)) => {
                let t = topics.entry(m.topic.clone()).or_insert(TopicInfo {
                    name: m.topic,
                    type_name: m.schema,
                    messages: Some(0),
                });
                t.messages = t.messages.map(|n| n + 1);
            }
            Ok(None) => break,
            // Damage is reported again, with its offset, when the messages are read.
            Err(e) if !topics.is_empty() => {
                tracing::warn!("{e}");
                break;
            }
            Err(e) => return Err(e),
        }
    }
    Ok(topics.into_values().collect())
}

/// One message with what is needed to route and decode it.
pub(crate) struct Raw {
    pub topic: String,
    pub schema: String,
    pub encoding: String,
    pub log_time: u64,
    pub data: Vec<u8>,
}

/// Streams linked messages from a file.
pub(crate) struct Stream {
    file: File,
    reader: MessageReader,
    offset: u64,
}

impl Stream {
    pub fn new(mut file: File) -> Self {
        // The message reader starts at the file's first byte (it checks the magic itself).
        let _ = file.seek(SeekFrom::Start(0));
        let options = LinearReaderOptions::default()
            .with_record_length_limit(RECORD_LIMIT)
            .with_validate_chunk_crcs(true);
        Stream {
            file,
            reader: MessageReader::new_with_options(options),
            offset: 0,
        }
    }

    pub fn offset(&self) -> u64 {
        self.offset
    }

    pub fn next(&mut self, path: &Path) -> Result<Option<Raw>, BagError> {
        while let Some(event) = self.reader.next_event() {
            match event.map_err(|e| mcap_err(path, self.offset, e))? {
                MessageReadEvent::ReadRequest(n) => {
                    let got = self
                        .file
                        .read(self.reader.insert(n))
                        .map_err(|e| io_err(path, e))?;
                    self.offset += got as u64;
                    self.reader.notify_read(got);
                }
                MessageReadEvent::Message(m) => {
                    let schema = m.channel.schema.as_ref().map(|s| s.name.clone());
                    return Ok(Some(Raw {
                        topic: m.channel.topic.clone(),
                        schema: schema.unwrap_or_default(),
                        encoding: m.channel.message_encoding.clone(),
                        log_time: m.log_time,
                        data: m.data.into_owned(),
                    }));
                }
            }
        }
        Ok(None)
    }
}
