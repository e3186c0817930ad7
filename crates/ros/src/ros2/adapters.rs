//! Raw CDR in and out of `rustdds`, bypassing serde: RTPS hands a reader the payload after its
//! 4-byte encapsulation header, and takes from a writer the bytes after it plus the
//! representation to announce. Decoding goes straight to this crate's codec; encoding hands
//! over a buffer the codec already wrote (zero-copy: a `Bytes` view past its header).

use std::convert::Infallible;

use rustdds::RepresentationIdentifier;
use rustdds::bytes::Bytes;
use rustdds::no_key::{Decode, DefaultDecoder, DeserializerAdapter, SerializerAdapter};

use crate::DecodeError;
use crate::codec;
use crate::pointcloud2::PointCloud2;

/// A received PointCloud2 sample: the message, or why it does not decode. Decoding never fails
/// at the DDS level, so a malformed sample is taken (and reported) instead of stalling the
/// reader.
pub struct SampleIn(pub Result<PointCloud2, DecodeError>);

impl DeserializerAdapter<SampleIn> for SampleIn {
    type Error = Infallible;
    type Decoded = SampleIn;

    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &[
            RepresentationIdentifier::CDR_LE,
            RepresentationIdentifier::CDR_BE,
        ]
    }

    fn transform_decoded(decoded: SampleIn) -> SampleIn {
        decoded
    }
}

impl DefaultDecoder<SampleIn> for SampleIn {
    type Decoder = PointCloud2Decoder;
    const DECODER: PointCloud2Decoder = PointCloud2Decoder;
}

/// Decodes a PointCloud2 body with [`codec::decode_cdr_body`].
#[derive(Clone, Copy, Debug)]
pub struct PointCloud2Decoder;

impl<'de> Decode<'de, SampleIn> for PointCloud2Decoder {
    type Error = Infallible;

    fn decode_bytes(
        self,
        input: &'de [u8],
        encoding: RepresentationIdentifier,
    ) -> Result<SampleIn, Infallible> {
        Ok(SampleIn(codec::decode_cdr_body(
            input,
            encoding == RepresentationIdentifier::CDR_BE,
        )))
    }
}

/// A message to send: its little-endian CDR body, without the encapsulation header.
#[derive(Clone, Debug)]
pub struct CdrBody(Bytes);

impl CdrBody {
    /// From a buffer the codec wrote (encapsulation header `00 01 00 00`, CDR little-endian,
    /// then the body); anything else is refused.
    pub fn from_encoded(cdr: Vec<u8>) -> Result<CdrBody, String> {
        if cdr.len() < 4 || cdr[..2] != [0, 1] {
            return Err(format!(
                "not a little-endian CDR message (starts {:02x?})",
                &cdr[..cdr.len().min(4)]
            ));
        }
        Ok(CdrBody(Bytes::from(cdr).slice(4..)))
    }

    /// The body's bytes.
    pub fn as_bytes(&self) -> &[u8] {
        &self.0
    }
}

/// Writes a [`CdrBody`] as it is, announced as CDR little-endian.
pub struct RawCdrOut;

impl SerializerAdapter<CdrBody> for RawCdrOut {
    type Error = Infallible;

    fn output_encoding() -> RepresentationIdentifier {
        RepresentationIdentifier::CDR_LE
    }

    fn to_bytes(value: &CdrBody) -> Result<Bytes, Infallible> {
        Ok(value.0.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pointcloud2::{Datatype, Header, PointField, Stamp};

    #[test]
    fn what_a_writer_sends_a_reader_decodes_to_the_same_message() {
        let m = PointCloud2 {
            header: Header {
                seq: 0,
                stamp: Stamp { sec: 3, nanosec: 4 },
                frame_id: "camera_rgb_optical_frame".into(),
            },
            height: 1,
            width: 2,
            fields: vec![
                PointField::new("x", 0, Datatype::Float32),
                PointField::new("y", 4, Datatype::Float32),
                PointField::new("z", 8, Datatype::Float32),
            ],
            is_bigendian: false,
            point_step: 12,
            row_step: 24,
            data: (0..24).collect(),
            is_dense: true,
        };
        let body = CdrBody::from_encoded(codec::encode_cdr(&m)).unwrap();
        let wire = RawCdrOut::to_bytes(&body).unwrap();
        assert_eq!(
            RawCdrOut::output_encoding(),
            RepresentationIdentifier::CDR_LE
        );
        let got = PointCloud2Decoder
            .decode_bytes(&wire, RepresentationIdentifier::CDR_LE)
            .unwrap();
        assert_eq!(got.0.unwrap(), m);
        // Garbage is a decode error for that sample, not a DDS failure.
        let bad = PointCloud2Decoder
            .decode_bytes(&[1, 2, 3], RepresentationIdentifier::CDR_LE)
            .unwrap();
        assert!(bad.0.is_err());
        assert!(
            CdrBody::from_encoded(vec![0, 0, 0, 0]).is_err(),
            "big-endian refused"
        );
        assert!(CdrBody::from_encoded(vec![0]).is_err());
    }
}
