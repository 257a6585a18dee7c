//! An XML-RPC call with a time limit on every step, for the node's own calls to other ROS nodes
//! (`requestTopic` to a publisher). xml_rpc's client (hyper 0.10 underneath) has no timeout and
//! cannot be given one, so a publisher that accepted the connection and never answered held the
//! discovery thread of its topic for ever: no later publisher of the topic was found. The calls are
//! small (a request of a few hundred bytes, an answer of a few hundred), so this speaks HTTP/1.0 and
//! the subset of XML-RPC that ROS uses, and refuses an answer longer than `MAX_RESPONSE`.
use std::io::{Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::{Duration, Instant};

/// An answer longer than this is not a ROS node's: refused rather than buffered.
const MAX_RESPONSE: usize = 1 << 16;

/// An XML-RPC value (base64 and dateTime are not used by the ROS APIs called here).
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Int(i64),
    Bool(bool),
    Double(f64),
    Str(String),
    Array(Vec<Value>),
    Struct(Vec<(String, Value)>),
}

/// Calls `method` with `params` at `uri` (`http://host:port/path`); the answer's value, or why there
/// is none (a fault, a malformed answer, or `timeout` passed before the answer was complete).
pub fn call(uri: &str, method: &str, params: &[Value], timeout: Duration) -> Result<Value, String> {
    let deadline = Instant::now() + timeout;
    let url = xml_rpc::Url::parse(uri).map_err(|e| format!("bad URI {uri}: {e}"))?;
    let host = url.host_str().ok_or_else(|| format!("no host in {uri}"))?.to_string();
    let port = url.port_or_known_default().ok_or_else(|| format!("no port in {uri}"))?;
    let mut stream = connect(&host, port, deadline)?;
    let body = request_body(method, params);
    let request = format!(
        "POST {} HTTP/1.0\r\nHost: {host}:{port}\r\nUser-Agent: icgvins\r\nContent-Type: text/xml\r\nContent-Length: {}\r\n\r\n{body}",
        url.path(),
        body.len()
    );
    stream.set_write_timeout(Some(remaining(deadline)?)).map_err(|e| e.to_string())?;
    stream.write_all(request.as_bytes()).map_err(|e| format!("sending the call: {e}"))?;
    let answer = read_answer(&mut stream, deadline)?;
    parse_response(&answer)
}

fn remaining(deadline: Instant) -> Result<Duration, String> {
    let left = deadline.saturating_duration_since(Instant::now());
    if left.is_zero() {
        Err("timed out".into())
    } else {
        Ok(left)
    }
}

/// A TCP connection to `host:port` made before `deadline`, each address the name resolves to
/// tried in turn (a name may resolve to an IPv6 address first that the server does not listen on).
pub(crate) fn connect(host: &str, port: u16, deadline: Instant) -> Result<TcpStream, String> {
    let addrs = (host, port).to_socket_addrs().map_err(|e| format!("{host}:{port}: {e}"))?;
    let mut last = format!("{host}:{port}: no address");
    for addr in addrs {
        match TcpStream::connect_timeout(&addr, remaining(deadline)?) {
            Ok(s) => return Ok(s),
            Err(e) => last = format!("{addr}: {e}"),
        }
    }
    Err(last)
}

/// The HTTP answer's body: read until its `Content-Length` is in (a server that keeps the
/// connection open) or the server closes, within the deadline and `MAX_RESPONSE`.
fn read_answer(stream: &mut TcpStream, deadline: Instant) -> Result<String, String> {
    let mut buf = Vec::new();
    let mut chunk = [0u8; 4096];
    loop {
        if let Some((head, body)) = split_head(&buf) {
            if let Some(len) = content_length(head)? {
                if body.len() >= len {
                    return answer_body(head, &body[..len]);
                }
            }
        }
        stream.set_read_timeout(Some(remaining(deadline)?)).map_err(|e| e.to_string())?;
        let n = match stream.read(&mut chunk) {
            Ok(n) => n,
            Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {
                return Err("timed out waiting for the answer".into())
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(format!("reading the answer: {e}")),
        };
        if n == 0 {
            let (head, body) = split_head(&buf).ok_or("the connection closed before the answer's headers")?;
            return answer_body(head, body);
        }
        if buf.len() + n > MAX_RESPONSE {
            return Err(format!("an answer longer than {MAX_RESPONSE} bytes"));
        }
        buf.extend_from_slice(&chunk[..n]);
    }
}

fn split_head(buf: &[u8]) -> Option<(&str, &[u8])> {
    let end = buf.windows(4).position(|w| w == b"\r\n\r\n")?;
    Some((std::str::from_utf8(&buf[..end]).ok()?, &buf[end + 4..]))
}

fn content_length(head: &str) -> Result<Option<usize>, String> {
    for line in head.lines().skip(1) {
        if let Some((k, v)) = line.split_once(':') {
            if k.trim().eq_ignore_ascii_case("content-length") {
                return v.trim().parse().map(Some).map_err(|_| format!("a bad Content-Length: {}", v.trim()));
            }
        }
    }
    Ok(None)
}

fn answer_body(head: &str, body: &[u8]) -> Result<String, String> {
    let status = head.lines().next().unwrap_or_default();
    if status.split_whitespace().nth(1) != Some("200") {
        return Err(format!("the server answered {status}"));
    }
    String::from_utf8(body.to_vec()).map_err(|_| "an answer that is not UTF-8".into())
}

fn request_body(method: &str, params: &[Value]) -> String {
    let mut s = format!("<?xml version=\"1.0\"?><methodCall><methodName>{}</methodName><params>", escape(method));
    for p in params {
        s.push_str("<param>");
        write_value(&mut s, p);
        s.push_str("</param>");
    }
    s.push_str("</params></methodCall>");
    s
}

fn write_value(s: &mut String, v: &Value) {
    s.push_str("<value>");
    match v {
        Value::Int(i) => s.push_str(&format!("<int>{i}</int>")),
        Value::Bool(b) => s.push_str(&format!("<boolean>{}</boolean>", u8::from(*b))),
        Value::Double(d) => s.push_str(&format!("<double>{d}</double>")),
        Value::Str(t) => s.push_str(&format!("<string>{}</string>", escape(t))),
        Value::Array(items) => {
            s.push_str("<array><data>");
            items.iter().for_each(|i| write_value(s, i));
            s.push_str("</data></array>");
        }
        Value::Struct(members) => {
            s.push_str("<struct>");
            for (name, m) in members {
                s.push_str(&format!("<member><name>{}</name>", escape(name)));
                write_value(s, m);
                s.push_str("</member>");
            }
            s.push_str("</struct>");
        }
    }
    s.push_str("</value>");
}

fn escape(t: &str) -> String {
    t.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

fn unescape(t: &str) -> String {
    t.replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", "\"").replace("&apos;", "'").replace("&amp;", "&")
}

#[derive(Debug, PartialEq)]
enum Token {
    Open(String),
    Close(String),
    /// `<tag/>`
    Empty(String),
    Text(String),
}

/// The document's tags and text (declarations and comments left out).
fn tokens(doc: &str) -> Result<Vec<Token>, String> {
    let mut out = Vec::new();
    let mut rest = doc;
    while !rest.is_empty() {
        if let Some(after) = rest.strip_prefix("<!--") {
            let end = after.find("-->").ok_or("an unterminated comment")?;
            rest = &after[end + 3..];
        } else if let Some(after) = rest.strip_prefix("<?") {
            let end = after.find("?>").ok_or("an unterminated declaration")?;
            rest = &after[end + 2..];
        } else if let Some(after) = rest.strip_prefix('<') {
            let end = after.find('>').ok_or("an unterminated tag")?;
            let tag = &after[..end];
            // The element's name, without attributes (XML-RPC has none, a server may add some).
            let name = |t: &str| t.split_whitespace().next().unwrap_or_default().to_string();
            out.push(if let Some(closing) = tag.strip_prefix('/') {
                Token::Close(name(closing))
            } else if let Some(empty) = tag.strip_suffix('/') {
                Token::Empty(name(empty))
            } else {
                Token::Open(name(tag))
            });
            rest = &after[end + 1..];
        } else {
            let end = rest.find('<').unwrap_or(rest.len());
            out.push(Token::Text(unescape(&rest[..end])));
            rest = &rest[end..];
        }
    }
    Ok(out)
}

/// Reads the token stream; whitespace between elements is skipped.
struct Parser {
    tokens: Vec<Token>,
    at: usize,
}

impl Parser {
    fn skip_space(&mut self) {
        while matches!(self.tokens.get(self.at), Some(Token::Text(t)) if t.trim().is_empty()) {
            self.at += 1;
        }
    }

    fn expect(&mut self, want: Token) -> Result<(), String> {
        self.skip_space();
        if self.tokens.get(self.at) == Some(&want) {
            self.at += 1;
            Ok(())
        } else {
            Err(format!("expected {want:?}, found {:?}", self.tokens.get(self.at)))
        }
    }

    fn open(&mut self, name: &str) -> Result<(), String> {
        self.expect(Token::Open(name.into()))
    }

    fn close(&mut self, name: &str) -> Result<(), String> {
        self.expect(Token::Close(name.into()))
    }

    fn peek_open(&mut self, name: &str) -> bool {
        self.skip_space();
        matches!(self.tokens.get(self.at), Some(Token::Open(n)) if n == name)
    }

    /// The text up to `</name>` (empty when there is none).
    fn text_until(&mut self, name: &str) -> Result<String, String> {
        let text = match self.tokens.get(self.at) {
            Some(Token::Text(t)) => {
                self.at += 1;
                t.clone()
            }
            _ => String::new(),
        };
        self.close(name)?;
        Ok(text)
    }

    fn closes_at(&self, at: usize, name: &str) -> bool {
        matches!(self.tokens.get(at), Some(Token::Close(n)) if n == name)
    }

    fn value(&mut self) -> Result<Value, String> {
        self.open("value")?;
        if let Some(Token::Text(t)) = self.tokens.get(self.at) {
            // Text without a type element is a string, its whitespace kept; whitespace before an
            // element is layout.
            if !t.trim().is_empty() || self.closes_at(self.at + 1, "value") {
                let t = t.clone();
                self.at += 1;
                self.close("value")?;
                return Ok(Value::Str(t));
            }
            self.at += 1;
        }
        let v = match self.tokens.get(self.at) {
            Some(Token::Close(n)) if n == "value" => Value::Str(String::new()),
            Some(Token::Empty(n)) if n == "string" => {
                self.at += 1;
                Value::Str(String::new())
            }
            Some(Token::Open(n)) => {
                let kind = n.clone();
                self.at += 1;
                self.typed(&kind)?
            }
            t => return Err(format!("a value of an unknown form: {t:?}")),
        };
        self.close("value")?;
        Ok(v)
    }

    /// The value inside `<kind>`, which has been read.
    fn typed(&mut self, kind: &str) -> Result<Value, String> {
        let number = |t: String| t.trim().parse::<i64>().map_err(|_| format!("a bad <{kind}>: {t}"));
        Ok(match kind {
            "int" | "i4" | "i8" => Value::Int(number(self.text_until(kind)?)?),
            "boolean" => Value::Bool(number(self.text_until(kind)?)? != 0),
            "double" => {
                let t = self.text_until(kind)?;
                Value::Double(t.trim().parse().map_err(|_| format!("a bad <double>: {t}"))?)
            }
            "string" => Value::Str(self.text_until(kind)?),
            "array" => {
                self.open("data")?;
                let mut items = Vec::new();
                while self.peek_open("value") {
                    items.push(self.value()?);
                }
                self.close("data")?;
                self.close("array")?;
                Value::Array(items)
            }
            "struct" => {
                let mut members = Vec::new();
                while self.peek_open("member") {
                    self.at += 1;
                    self.open("name")?;
                    let name = self.text_until("name")?;
                    members.push((name, self.value()?));
                    self.close("member")?;
                }
                self.close("struct")?;
                Value::Struct(members)
            }
            other => return Err(format!("a value of type <{other}>, not used by ROS")),
        })
    }
}

/// A `methodResponse`: its one parameter, or its fault as an error.
fn parse_response(doc: &str) -> Result<Value, String> {
    let mut p = Parser { tokens: tokens(doc)?, at: 0 };
    p.open("methodResponse")?;
    if p.peek_open("fault") {
        p.at += 1;
        let fault = p.value()?;
        let member = |name: &str| match &fault {
            Value::Struct(m) => m.iter().find(|(n, _)| n == name).map(|(_, v)| v.clone()),
            _ => None,
        };
        return Err(format!("fault {:?}: {:?}", member("faultCode"), member("faultString")));
    }
    p.open("params")?;
    p.open("param")?;
    let v = p.value()?;
    p.close("param")?;
    p.close("params")?;
    p.close("methodResponse")?;
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::TcpListener;

    /// As rospy's xmlrpclib writes it (`<int>`, typed strings, newlines between elements).
    const ROSPY: &str = "<?xml version='1.0'?>\n<methodResponse>\n<params>\n<param>\n<value><array><data>\n\
        <value><int>1</int></value>\n<value><string>ready on 10.0.0.2:41234</string></value>\n\
        <value><array><data>\n<value><string>TCPROS</string></value>\n<value><string>robot-pc</string></value>\n\
        <value><int>41234</int></value>\n</data></array></value>\n</data></array></value>\n</param>\n</params>\n</methodResponse>\n";
    /// As roscpp's XmlRpc++ writes it (`<i4>`, untyped strings, one line).
    const ROSCPP: &str = "<?xml version=\"1.0\"?>\r\n<methodResponse><params><param>\r\n\t<value><array><data><value><i4>1</i4></value>\
        <value></value><value><array><data><value>TCPROS</value><value>10.0.0.7</value><value><i4>39157</i4></value></data></array></value>\
        </data></array></value>\r\n</param></params></methodResponse>\r\n";

    fn tcpros(host: &str, port: i64, status: &str) -> Value {
        Value::Array(vec![
            Value::Int(1),
            Value::Str(status.into()),
            Value::Array(vec![Value::Str("TCPROS".into()), Value::Str(host.into()), Value::Int(port)]),
        ])
    }

    #[test]
    fn the_answers_of_rospy_and_roscpp_parse() {
        assert_eq!(parse_response(ROSPY), Ok(tcpros("robot-pc", 41234, "ready on 10.0.0.2:41234")));
        assert_eq!(parse_response(ROSCPP), Ok(tcpros("10.0.0.7", 39157, "")));
        let fault = "<methodResponse><fault><value><struct><member><name>faultCode</name><value><int>-1</int></value></member>\
            <member><name>faultString</name><value><string>no such topic &lt;/x&gt;</string></value></member></struct></value></fault></methodResponse>";
        let e = parse_response(fault).unwrap_err();
        assert!(e.contains("Int(-1)") && e.contains("no such topic </x>"), "{e}");
        assert!(parse_response("<methodResponse><params><param><value><array><data>").is_err());
        assert!(parse_response("<methodResponse><params><param><value><int>x</int></value></param></params></methodResponse>").is_err());
    }

    #[test]
    fn a_request_is_what_a_ros_server_reads() {
        let params = [Value::Str("/icgvins".into()), Value::Array(vec![Value::Array(vec![Value::Str("TCPROS".into())])])];
        let body = request_body("requestTopic", &params);
        assert_eq!(
            body,
            "<?xml version=\"1.0\"?><methodCall><methodName>requestTopic</methodName><params><param><value><string>/icgvins</string>\
             </value></param><param><value><array><data><value><array><data><value><string>TCPROS</string></value></data></array>\
             </value></data></array></value></param></params></methodCall>"
        );
        // Escaped text comes back as it was.
        let answer =
            format!("<methodResponse><params><param><value><string>{}</string></value></param></params></methodResponse>", escape("a<b&c"));
        assert_eq!(parse_response(&answer), Ok(Value::Str("a<b&c".into())));
    }

    /// A server on a free local port that handles one connection with `serve`.
    fn server(serve: impl FnOnce(TcpStream) + Send + 'static) -> String {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let port = listener.local_addr().unwrap().port();
        std::thread::spawn(move || {
            if let Ok((s, _)) = listener.accept() {
                serve(s);
            }
        });
        format!("http://127.0.0.1:{port}/")
    }

    /// Reads the request up to the end of its body.
    fn read_request(s: &mut TcpStream) -> String {
        let mut buf = Vec::new();
        let mut chunk = [0u8; 1024];
        while !String::from_utf8_lossy(&buf).contains("</methodCall>") {
            let n = s.read(&mut chunk).unwrap();
            assert!(n > 0, "the request ended early");
            buf.extend_from_slice(&chunk[..n]);
        }
        String::from_utf8(buf).unwrap()
    }

    #[test]
    fn a_server_that_keeps_the_connection_open_is_answered_from_its_length() {
        let (tx, rx) = std::sync::mpsc::channel();
        let uri = server(move |mut s| {
            tx.send(read_request(&mut s)).unwrap();
            let answer = format!("HTTP/1.1 200 OK\r\nContent-Type: text/xml\r\ncontent-length: {}\r\n\r\n{ROSPY}", ROSPY.len());
            s.write_all(answer.as_bytes()).unwrap();
            // Kept open past the caller's time limit: the answer must come from its length.
            std::thread::sleep(Duration::from_secs(3));
        });
        let v = call(&uri, "requestTopic", &[Value::Str("/icgvins".into())], Duration::from_secs(2));
        assert_eq!(v, Ok(tcpros("robot-pc", 41234, "ready on 10.0.0.2:41234")));
        let request = rx.recv().unwrap();
        assert!(request.starts_with("POST / HTTP/1.0\r\n") && request.contains("<methodName>requestTopic</methodName>"), "{request}");
    }

    #[test]
    fn a_server_that_never_answers_times_out() {
        let uri = server(|mut s| {
            let _ = read_request(&mut s);
            std::thread::sleep(Duration::from_secs(5));
        });
        let e = call(&uri, "requestTopic", &[], Duration::from_millis(300)).unwrap_err();
        assert!(e.contains("timed out"), "{e}");
    }

    #[test]
    fn an_endless_answer_is_refused_and_an_error_status_reported() {
        let uri = server(|mut s| {
            let _ = read_request(&mut s);
            let _ = s.write_all(b"HTTP/1.0 200 OK\r\n\r\n");
            let junk = vec![b'x'; 8192];
            while s.write_all(&junk).is_ok() {}
        });
        let e = call(&uri, "requestTopic", &[], Duration::from_secs(5)).unwrap_err();
        assert!(e.contains("longer than"), "{e}");
        let uri = server(|mut s| {
            let _ = read_request(&mut s);
            let _ = s.write_all(b"HTTP/1.0 500 Internal Server Error\r\nContent-Length: 0\r\n\r\n");
        });
        let e = call(&uri, "requestTopic", &[], Duration::from_secs(5)).unwrap_err();
        assert!(e.contains("500"), "{e}");
    }
}
