//! The little XML-RPC that ROS 1 speaks: values, calls and responses, over HTTP/1.0-style
//! requests. Enough for the master and slave APIs (ints, booleans, strings, doubles, arrays,
//! structs); no external XML parser, and every malformed input is an error, not a panic.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::Duration;

/// An XML-RPC value.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// `<int>` / `<i4>`.
    Int(i32),
    /// `<boolean>`.
    Bool(bool),
    /// `<string>` or bare text.
    Str(String),
    /// `<double>`.
    Double(f64),
    /// `<array>`.
    Array(Vec<Value>),
    /// `<struct>`.
    Struct(Vec<(String, Value)>),
}

impl Value {
    /// The integer, if this is one.
    pub fn as_int(&self) -> Option<i32> {
        match self {
            Value::Int(i) => Some(*i),
            _ => None,
        }
    }

    /// The string, if this is one.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::Str(s) => Some(s),
            _ => None,
        }
    }

    /// The elements, if this is an array.
    pub fn as_array(&self) -> Option<&[Value]> {
        match self {
            Value::Array(a) => Some(a),
            _ => None,
        }
    }

    fn write(&self, out: &mut String) {
        out.push_str("<value>");
        match self {
            Value::Int(i) => out.push_str(&format!("<int>{i}</int>")),
            Value::Bool(b) => out.push_str(&format!("<boolean>{}</boolean>", *b as u8)),
            Value::Str(s) => {
                out.push_str("<string>");
                escape(s, out);
                out.push_str("</string>");
            }
            Value::Double(d) => out.push_str(&format!("<double>{d}</double>")),
            Value::Array(a) => {
                out.push_str("<array><data>");
                for v in a {
                    v.write(out);
                }
                out.push_str("</data></array>");
            }
            Value::Struct(m) => {
                out.push_str("<struct>");
                for (k, v) in m {
                    out.push_str("<member><name>");
                    escape(k, out);
                    out.push_str("</name>");
                    v.write(out);
                    out.push_str("</member>");
                }
                out.push_str("</struct>");
            }
        }
        out.push_str("</value>");
    }
}

impl From<&str> for Value {
    fn from(s: &str) -> Self {
        Value::Str(s.to_owned())
    }
}

impl From<i32> for Value {
    fn from(i: i32) -> Self {
        Value::Int(i)
    }
}

/// What went wrong in an XML-RPC exchange.
#[derive(Debug, thiserror::Error)]
pub enum RpcError {
    /// Network failure.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// The peer's bytes are not XML-RPC.
    #[error("malformed XML-RPC: {0}")]
    Malformed(String),
    /// The peer answered with a fault.
    #[error("XML-RPC fault: {0}")]
    Fault(String),
}

fn escape(s: &str, out: &mut String) {
    for c in s.chars() {
        match c {
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' => out.push_str("&amp;"),
            _ => out.push(c),
        }
    }
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

/// A methodCall document.
pub fn call_xml(method: &str, params: &[Value]) -> String {
    let mut out = String::from("<?xml version=\"1.0\"?><methodCall><methodName>");
    escape(method, &mut out);
    out.push_str("</methodName><params>");
    for p in params {
        out.push_str("<param>");
        p.write(&mut out);
        out.push_str("</param>");
    }
    out.push_str("</params></methodCall>");
    out
}

/// A methodResponse document with one value.
pub fn response_xml(value: &Value) -> String {
    let mut out = String::from("<?xml version=\"1.0\"?><methodResponse><params><param>");
    value.write(&mut out);
    out.push_str("</param></params></methodResponse>");
    out
}

/// A fault response.
pub fn fault_xml(message: &str) -> String {
    let mut out = String::from("<?xml version=\"1.0\"?><methodResponse><fault>");
    Value::Struct(vec![
        ("faultCode".into(), Value::Int(-1)),
        ("faultString".into(), Value::Str(message.into())),
    ])
    .write(&mut out);
    out.push_str("</fault></methodResponse>");
    out
}

/// A tiny pull tokenizer over XML: tags and text, declarations and comments skipped.
struct Tokens<'a> {
    s: &'a str,
}

#[derive(Debug, PartialEq)]
enum Tok<'a> {
    Open(&'a str),
    Close(&'a str),
    Empty(&'a str),
    Text(&'a str),
}

impl<'a> Tokens<'a> {
    fn next(&mut self) -> Result<Option<Tok<'a>>, RpcError> {
        loop {
            if self.s.is_empty() {
                return Ok(None);
            }
            if let Some(rest) = self.s.strip_prefix('<') {
                let end = rest
                    .find('>')
                    .ok_or_else(|| RpcError::Malformed("unclosed tag".into()))?;
                let tag = &rest[..end];
                self.s = &rest[end + 1..];
                if tag.starts_with('?') || tag.starts_with('!') {
                    continue;
                }
                // Attributes are not used by XML-RPC; keep the name.
                let name_of = |t: &'a str| t.split_whitespace().next().unwrap_or("");
                return Ok(Some(if let Some(n) = tag.strip_prefix('/') {
                    Tok::Close(name_of(n))
                } else if let Some(n) = tag.strip_suffix('/') {
                    Tok::Empty(name_of(n))
                } else {
                    Tok::Open(name_of(tag))
                }));
            }
            let end = self.s.find('<').unwrap_or(self.s.len());
            let text = &self.s[..end];
            self.s = &self.s[end..];
            return Ok(Some(Tok::Text(text)));
        }
    }

    /// Next token that is not whitespace-only text.
    fn next_sig(&mut self) -> Result<Option<Tok<'a>>, RpcError> {
        loop {
            match self.next()? {
                Some(Tok::Text(t)) if t.trim().is_empty() => continue,
                other => return Ok(other),
            }
        }
    }

    fn expect_open(&mut self, name: &str) -> Result<(), RpcError> {
        match self.next_sig()? {
            Some(Tok::Open(n)) if n == name => Ok(()),
            other => Err(RpcError::Malformed(format!(
                "expected <{name}>, found {other:?}"
            ))),
        }
    }

    fn expect_close(&mut self, name: &str) -> Result<(), RpcError> {
        match self.next_sig()? {
            Some(Tok::Close(n)) if n == name => Ok(()),
            other => Err(RpcError::Malformed(format!(
                "expected </{name}>, found {other:?}"
            ))),
        }
    }

    /// Text up to the closing tag `name` (empty if there is none).
    fn text_until(&mut self, name: &str) -> Result<String, RpcError> {
        match self.next()? {
            Some(Tok::Text(t)) => {
                self.expect_close(name)?;
                Ok(unescape(t))
            }
            Some(Tok::Close(n)) if n == name => Ok(String::new()),
            other => Err(RpcError::Malformed(format!(
                "expected text in <{name}>, found {other:?}"
            ))),
        }
    }

    /// A `<value>…</value>`, the opening tag already consumed.
    fn value_body(&mut self, depth: usize) -> Result<Value, RpcError> {
        if depth > 32 {
            return Err(RpcError::Malformed("values nested too deeply".into()));
        }
        let v = match self.next()? {
            Some(Tok::Text(t)) => {
                // Bare text is a string, unless it is whitespace before a typed tag.
                if t.trim().is_empty() {
                    return match self.next()? {
                        Some(Tok::Close("value")) => Ok(Value::Str(unescape(t))),
                        Some(Tok::Open(tag)) => {
                            let v = self.typed(tag, depth)?;
                            self.expect_close("value")?;
                            Ok(v)
                        }
                        Some(Tok::Empty(tag)) => {
                            let v = empty_typed(tag)?;
                            self.expect_close("value")?;
                            Ok(v)
                        }
                        other => Err(RpcError::Malformed(format!("bad value: {other:?}"))),
                    };
                }
                self.expect_close("value")?;
                return Ok(Value::Str(unescape(t)));
            }
            Some(Tok::Close("value")) => return Ok(Value::Str(String::new())),
            Some(Tok::Open(tag)) => self.typed(tag, depth)?,
            Some(Tok::Empty(tag)) => empty_typed(tag)?,
            other => return Err(RpcError::Malformed(format!("bad value: {other:?}"))),
        };
        self.expect_close("value")?;
        Ok(v)
    }

    fn typed(&mut self, tag: &str, depth: usize) -> Result<Value, RpcError> {
        let bad = |t: &str| RpcError::Malformed(format!("bad <{tag}> {t:?}"));
        Ok(match tag {
            "int" | "i4" => {
                let t = self.text_until(tag)?;
                Value::Int(t.trim().parse().map_err(|_| bad(&t))?)
            }
            "boolean" => {
                let t = self.text_until(tag)?;
                Value::Bool(match t.trim() {
                    "1" | "true" => true,
                    "0" | "false" => false,
                    _ => return Err(bad(&t)),
                })
            }
            "double" => {
                let t = self.text_until(tag)?;
                Value::Double(t.trim().parse().map_err(|_| bad(&t))?)
            }
            "string" => Value::Str(self.text_until(tag)?),
            "array" => {
                let mut items = Vec::new();
                match self.next_sig()? {
                    Some(Tok::Open("data")) => loop {
                        match self.next_sig()? {
                            Some(Tok::Open("value")) => items.push(self.value_body(depth + 1)?),
                            Some(Tok::Close("data")) => break,
                            other => {
                                return Err(RpcError::Malformed(format!("in array: {other:?}")));
                            }
                        }
                    },
                    Some(Tok::Empty("data")) => {}
                    other => {
                        return Err(RpcError::Malformed(format!(
                            "array without data: {other:?}"
                        )));
                    }
                }
                self.expect_close("array")?;
                Value::Array(items)
            }
            "struct" => {
                let mut members = Vec::new();
                loop {
                    match self.next_sig()? {
                        Some(Tok::Open("member")) => {
                            self.expect_open("name")?;
                            let name = self.text_until("name")?;
                            self.expect_open("value")?;
                            members.push((name, self.value_body(depth + 1)?));
                            self.expect_close("member")?;
                        }
                        Some(Tok::Close("struct")) => break,
                        other => return Err(RpcError::Malformed(format!("in struct: {other:?}"))),
                    }
                }
                Value::Struct(members)
            }
            other => return Err(RpcError::Malformed(format!("unknown type <{other}>"))),
        })
    }
}

fn empty_typed(tag: &str) -> Result<Value, RpcError> {
    match tag {
        "string" => Ok(Value::Str(String::new())),
        "array" => Ok(Value::Array(Vec::new())),
        "struct" => Ok(Value::Struct(Vec::new())),
        other => Err(RpcError::Malformed(format!("empty <{other}/>"))),
    }
}

/// Parse a methodCall: method name and parameters.
pub fn parse_call(xml: &str) -> Result<(String, Vec<Value>), RpcError> {
    let mut t = Tokens { s: xml };
    t.expect_open("methodCall")?;
    t.expect_open("methodName")?;
    let name = t.text_until("methodName")?.trim().to_owned();
    let mut params = Vec::new();
    match t.next_sig()? {
        Some(Tok::Open("params")) => loop {
            match t.next_sig()? {
                Some(Tok::Open("param")) => {
                    t.expect_open("value")?;
                    params.push(t.value_body(0)?);
                    t.expect_close("param")?;
                }
                Some(Tok::Close("params")) => break,
                other => return Err(RpcError::Malformed(format!("in params: {other:?}"))),
            }
        },
        Some(Tok::Empty("params")) | Some(Tok::Close("methodCall")) => {}
        other => return Err(RpcError::Malformed(format!("after methodName: {other:?}"))),
    }
    Ok((name, params))
}

/// Parse a methodResponse: its value, or the fault as an error.
pub fn parse_response(xml: &str) -> Result<Value, RpcError> {
    let mut t = Tokens { s: xml };
    t.expect_open("methodResponse")?;
    match t.next_sig()? {
        Some(Tok::Open("params")) => {
            t.expect_open("param")?;
            t.expect_open("value")?;
            t.value_body(0)
        }
        Some(Tok::Open("fault")) => {
            t.expect_open("value")?;
            let v = t.value_body(0)?;
            let msg = match &v {
                Value::Struct(m) => m
                    .iter()
                    .find(|(k, _)| k == "faultString")
                    .and_then(|(_, v)| v.as_str())
                    .unwrap_or("(no faultString)")
                    .to_owned(),
                other => format!("{other:?}"),
            };
            Err(RpcError::Fault(msg))
        }
        other => Err(RpcError::Malformed(format!(
            "response without params: {other:?}"
        ))),
    }
}

/// Largest HTTP body accepted (ROS's XML-RPC bodies are a few KB).
const MAX_BODY: usize = 1 << 20;

/// Read one HTTP message (request or response) from a stream: the first line and the body.
pub fn read_http(stream: &mut impl Read) -> Result<(String, String), RpcError> {
    let mut r = BufReader::new(stream);
    let mut first = String::new();
    r.by_ref().take(8192).read_line(&mut first)?;
    if first.is_empty() {
        return Err(RpcError::Malformed("empty HTTP message".into()));
    }
    let mut length: Option<usize> = None;
    for _ in 0..100 {
        let mut line = String::new();
        r.by_ref().take(8192).read_line(&mut line)?;
        let line = line.trim_end();
        if line.is_empty() {
            break;
        }
        if let Some((k, v)) = line.split_once(':')
            && k.trim().eq_ignore_ascii_case("content-length")
        {
            length = Some(
                v.trim()
                    .parse()
                    .map_err(|_| RpcError::Malformed(format!("bad Content-Length {v:?}")))?,
            );
        }
    }
    let mut body = Vec::new();
    match length {
        Some(n) if n > MAX_BODY => {
            return Err(RpcError::Malformed(format!("HTTP body of {n} bytes")));
        }
        Some(n) => {
            r.take(n as u64).read_to_end(&mut body)?;
            if body.len() < n {
                return Err(RpcError::Malformed("HTTP body cut short".into()));
            }
        }
        None => {
            r.take(MAX_BODY as u64).read_to_end(&mut body)?;
        }
    }
    let body = String::from_utf8(body).map_err(|_| RpcError::Malformed("body not UTF-8".into()))?;
    Ok((first.trim_end().to_owned(), body))
}

/// Write an HTTP response carrying XML.
pub fn write_http_response(stream: &mut impl Write, xml: &str) -> std::io::Result<()> {
    write!(
        stream,
        "HTTP/1.0 200 OK\r\nServer: gpsort\r\nContent-Type: text/xml\r\nContent-Length: {}\r\n\r\n{xml}",
        xml.len()
    )?;
    stream.flush()
}

/// Split `http://host:port/` into host and port.
pub fn parse_uri(uri: &str) -> Option<(String, u16)> {
    let rest = uri.strip_prefix("http://")?;
    let hostport = rest.split('/').next()?;
    let (host, port) = hostport.rsplit_once(':')?;
    Some((host.to_owned(), port.parse().ok()?))
}

/// Call `method` at `uri` and return the response value.
pub fn call(
    uri: &str,
    method: &str,
    params: &[Value],
    timeout: Duration,
) -> Result<Value, RpcError> {
    let (host, port) =
        parse_uri(uri).ok_or_else(|| RpcError::Malformed(format!("bad URI {uri}")))?;
    let addr = (host.as_str(), port)
        .to_socket_addrs()?
        .next()
        .ok_or_else(|| RpcError::Malformed(format!("cannot resolve {host}")))?;
    let mut s = TcpStream::connect_timeout(&addr, timeout)?;
    s.set_read_timeout(Some(timeout))?;
    s.set_write_timeout(Some(timeout))?;
    let body = call_xml(method, params);
    write!(
        s,
        "POST / HTTP/1.1\r\nHost: {host}:{port}\r\nUser-Agent: gpsort\r\nContent-Type: text/xml\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )?;
    s.flush()?;
    let (status, body) = read_http(&mut s)?;
    if !status.contains(" 200") {
        return Err(RpcError::Malformed(format!("HTTP status {status}")));
    }
    parse_response(&body)
}

/// ROS's `[code, status message, value]` convention: the value if code is 1.
pub fn ros_result(v: Value, what: &str) -> Result<Value, RpcError> {
    match v {
        Value::Array(mut a) if a.len() == 3 => {
            let value = a.pop().expect("3 elements");
            let msg = a[1].as_str().unwrap_or("").to_owned();
            match a[0].as_int() {
                Some(1) => Ok(value),
                _ => Err(RpcError::Fault(format!("{what}: {msg}"))),
            }
        }
        other => Err(RpcError::Malformed(format!(
            "{what}: expected [code, msg, value], got {other:?}"
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calls_round_trip_and_python_style_responses_parse() {
        let params = vec![
            Value::from("/gpsort"),
            Value::from("/cloud"),
            Value::Array(vec![Value::Array(vec![Value::from("TCPROS")])]),
            Value::Int(-3),
            Value::Bool(true),
            Value::Struct(vec![("a".into(), Value::Double(0.5))]),
            Value::from("a < b & c"),
        ];
        let (m, p) = parse_call(&call_xml("requestTopic", &params)).unwrap();
        assert_eq!(m, "requestTopic");
        assert_eq!(p, params);
        // What Python's xmlrpc.server sends: newlines, <int>, bare-text strings, empty data.
        let py = "<?xml version='1.0'?>\n<methodResponse>\n<params>\n<param>\n<value><array><data>\n\
                  <value><int>1</int></value>\n<value><string>Subscribed to [/cloud]</string></value>\n\
                  <value><array><data>\n<value><string>http://127.0.0.1:4000/</string></value>\n\
                  </data></array></value>\n</data></array></value>\n</param>\n</params>\n</methodResponse>\n";
        let v = ros_result(parse_response(py).unwrap(), "registerSubscriber").unwrap();
        assert_eq!(v, Value::Array(vec![Value::from("http://127.0.0.1:4000/")]));
        let bare =
            "<methodResponse><params><param><value>plain</value></param></params></methodResponse>";
        assert_eq!(parse_response(bare).unwrap(), Value::from("plain"));
        let empty = "<methodResponse><params><param><value><array><data/></array></value></param></params></methodResponse>";
        assert_eq!(parse_response(empty).unwrap(), Value::Array(vec![]));
        assert!(matches!(
            parse_response(&fault_xml("nope")),
            Err(RpcError::Fault(m)) if m == "nope"
        ));
        assert_eq!(
            parse_uri("http://host:11311/"),
            Some(("host".into(), 11311))
        );
    }

    #[test]
    fn garbage_is_an_error() {
        for bad in [
            "",
            "hello",
            "<methodCall>",
            "<methodCall><methodName>x</methodName><params><param><value><int>z</int></value>",
            "<methodCall><methodName>x</methodName><params><param><value><foo>1</foo></value></param></params></methodCall>",
            &"<value><array><data>".repeat(100),
        ] {
            assert!(parse_call(bad).is_err(), "{bad:?}");
            assert!(parse_response(bad).is_err(), "{bad:?}");
        }
    }
}
