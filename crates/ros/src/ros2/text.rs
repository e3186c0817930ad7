//! `std_msgs/msg/String` over the node: the topic type of documented JSON payloads (the live
//! sorting loop's instructions to a robot, and its answers).

use std::convert::Infallible;
use std::time::{Duration, Instant};

use rustdds::RepresentationIdentifier;
use rustdds::mio1;
use rustdds::no_key::{Decode, DefaultDecoder, DeserializerAdapter};

use super::{MsgType, Ros2Error, Ros2Node, wait_readable};
use crate::DecodeError;
use crate::wire::{Cursor, Writer};

/// `std_msgs/msg/String`.
pub const STRING: MsgType = MsgType {
    package: "std_msgs",
    name: "String",
};

/// A `std_msgs/String` as little-endian CDR, encapsulation header included (what
/// [`Ros2Node::publish`] takes).
pub fn encode_string(s: &str) -> Vec<u8> {
    let mut w = Writer::cdr(s.len() + 8, false);
    w.string(s);
    w.buf
}

/// The text of a `std_msgs/String` CDR body (after the encapsulation header).
pub fn decode_string_body(body: &[u8], big: bool) -> Result<String, DecodeError> {
    Cursor::cdr(body, 0, big).string("data")
}

/// A received `std_msgs/String`: the text, or why it does not decode.
pub struct TextIn(pub Result<String, DecodeError>);

impl DeserializerAdapter<TextIn> for TextIn {
    type Error = Infallible;
    type Decoded = TextIn;

    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &[
            RepresentationIdentifier::CDR_LE,
            RepresentationIdentifier::CDR_BE,
        ]
    }

    fn transform_decoded(decoded: TextIn) -> TextIn {
        decoded
    }
}

impl DefaultDecoder<TextIn> for TextIn {
    type Decoder = TextDecoder;
    const DECODER: TextDecoder = TextDecoder;
}

/// Decodes a `std_msgs/String` body.
#[derive(Clone, Copy, Debug)]
pub struct TextDecoder;

impl<'de> Decode<'de, TextIn> for TextDecoder {
    type Error = Infallible;

    fn decode_bytes(
        self,
        input: &'de [u8],
        encoding: RepresentationIdentifier,
    ) -> Result<TextIn, Infallible> {
        Ok(TextIn(decode_string_body(
            input,
            encoding == RepresentationIdentifier::CDR_BE,
        )))
    }
}

/// A `std_msgs/String` subscription (reliable, keep last 1 by default, as every topic of the
/// node).
pub struct TextSubscription {
    reader: rustdds::no_key::SimpleDataReader<TextIn, TextIn>,
    poll: mio1::Poll,
    events: mio1::Events,
}

impl Ros2Node {
    /// Subscribe to a `std_msgs/String` topic.
    pub fn subscribe_text(&self, topic: &str) -> Result<TextSubscription, Ros2Error> {
        let (reader, poll) = self.reader::<TextIn>(topic, STRING)?;
        Ok(TextSubscription {
            reader,
            poll,
            events: mio1::Events::with_capacity(4),
        })
    }
}

impl TextSubscription {
    /// The next message, waiting at most `timeout` (`None`: none came).
    pub fn next(&mut self, timeout: Duration) -> Option<Result<String, DecodeError>> {
        let deadline = Instant::now() + timeout;
        loop {
            self.reader.drain_read_notifications();
            match self.reader.try_take_one() {
                Ok(Some(change)) => return Some(change.into_value().0),
                Ok(None) => {}
                Err(e) => return Some(Err(DecodeError::Transport(format!("{e:?}")))),
            }
            if !wait_readable(&mut self.poll, &mut self.events, deadline) {
                return None;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strings_round_trip_as_ros2_writes_them() {
        let cdr = encode_string("{\"a\": 1}");
        // Encapsulation, then length 9 (with the NUL), the bytes and the NUL.
        assert_eq!(&cdr[..8], &[0, 1, 0, 0, 9, 0, 0, 0]);
        assert_eq!(cdr[cdr.len() - 1], 0);
        assert_eq!(decode_string_body(&cdr[4..], false).unwrap(), "{\"a\": 1}");
        assert!(decode_string_body(&[5, 0, 0, 0, b'a'], false).is_err());
    }
}
