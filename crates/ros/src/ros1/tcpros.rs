//! TCPROS framing: the connection header (a length-prefixed list of `key=value` fields) and
//! length-prefixed messages.

use std::collections::HashMap;
use std::io::{self, Read, Write};

/// Largest connection header accepted (real ones are a few KB, with the message definition).
const MAX_HEADER: u32 = 1 << 20;

/// Write a connection header.
pub fn write_header(w: &mut impl Write, fields: &[(&str, &str)]) -> io::Result<()> {
    let mut body = Vec::new();
    for (k, v) in fields {
        let f = format!("{k}={v}");
        body.extend_from_slice(&(f.len() as u32).to_le_bytes());
        body.extend_from_slice(f.as_bytes());
    }
    let mut out = (body.len() as u32).to_le_bytes().to_vec();
    out.extend(body);
    w.write_all(&out)?;
    w.flush()
}

fn invalid(msg: impl Into<String>) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, msg.into())
}

/// Read a connection header; malformed input is an `InvalidData` error.
pub fn read_header(r: &mut impl Read) -> io::Result<HashMap<String, String>> {
    let mut len = [0u8; 4];
    r.read_exact(&mut len)?;
    let len = u32::from_le_bytes(len);
    if len > MAX_HEADER {
        return Err(invalid(format!("connection header of {len} bytes")));
    }
    let mut buf = vec![0u8; len as usize];
    r.read_exact(&mut buf)?;
    let mut out = HashMap::new();
    let mut pos = 0usize;
    while pos < buf.len() {
        let n = buf
            .get(pos..pos + 4)
            .map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")) as usize)
            .ok_or_else(|| invalid("connection header field length cut short"))?;
        pos += 4;
        let field = buf
            .get(pos..pos.saturating_add(n))
            .ok_or_else(|| invalid("connection header field runs past the header"))?;
        pos += n;
        let text = std::str::from_utf8(field).map_err(|_| invalid("header field not UTF-8"))?;
        let (k, v) = text
            .split_once('=')
            .ok_or_else(|| invalid(format!("header field without `=`: {text:?}")))?;
        out.insert(k.to_owned(), v.to_owned());
    }
    Ok(out)
}

/// Read one message; messages longer than `limit` are refused (the stream is then unusable).
pub fn read_message(r: &mut impl Read, limit: u32) -> io::Result<Vec<u8>> {
    let mut len = [0u8; 4];
    r.read_exact(&mut len)?;
    let len = u32::from_le_bytes(len);
    if len > limit {
        return Err(invalid(format!("message of {len} bytes (limit {limit})")));
    }
    let mut buf = Vec::new();
    r.take(len as u64).read_to_end(&mut buf)?;
    if buf.len() < len as usize {
        return Err(io::Error::new(
            io::ErrorKind::UnexpectedEof,
            "message cut short",
        ));
    }
    Ok(buf)
}

/// Write one message.
pub fn write_message(w: &mut impl Write, msg: &[u8]) -> io::Result<()> {
    w.write_all(&(msg.len() as u32).to_le_bytes())?;
    w.write_all(msg)?;
    w.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_round_trip_and_garbage() {
        let mut b = Vec::new();
        write_header(
            &mut b,
            &[
                ("topic", "/a"),
                ("md5sum", "*"),
                ("message_definition", "x=y"),
            ],
        )
        .unwrap();
        let h = read_header(&mut &b[..]).unwrap();
        assert_eq!(h["topic"], "/a");
        assert_eq!(h["message_definition"], "x=y");
        assert!(read_header(&mut &b[..b.len() - 1]).is_err());
        assert!(read_header(&mut &[255u8, 255, 255, 255][..]).is_err());
        assert!(read_header(&mut &[4u8, 0, 0, 0, 9, 0, 0, 0][..]).is_err());
        let mut m = Vec::new();
        write_message(&mut m, b"abc").unwrap();
        assert_eq!(read_message(&mut &m[..], 10).unwrap(), b"abc");
        assert!(read_message(&mut &m[..], 2).is_err());
        assert!(read_message(&mut &m[..5], 10).is_err());
    }
}
