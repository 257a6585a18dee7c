//! A subscription that loses nothing: the IMU and GNSS topics over TCPROS, read by the node itself.
//!
//! rosrust's subscriber drops messages on an ordinary machine (`seq_gaps` says where and how many:
//! 20 of 8001 IMU messages in one idle 40 s `rosbag play`). Publishers write in bursts (rospy's
//! and roscpp's writer threads send what queued up together), rosrust's reader thread takes a burst
//! from the socket faster than the thread behind its 8-message queue is woken, and the rest of the
//! burst is thrown away. Here the reader hands each message straight to the node's own bounded
//! channel and waits when it is full: a slow estimator slows the socket (TCP holds the rest, then
//! the publisher's queue), as a ROS subscriber with a queue is expected to behave.
//!
//! The ROS graph sees an ordinary subscriber: it is registered with the master under the node's
//! name and its rosrust slave API. The master's `publisherUpdate` calls reach rosrust's slave,
//! which ignores a topic it has no subscription for, so publishers that come later are found by
//! asking the master for the system state every `DISCOVERY` (rosbag waits `--delay` for them).
use rosrust::Message;
use std::collections::HashMap;
use std::io::{Read, Write};
use std::net::{Shutdown, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// How often the master is asked for new publishers of the topic.
const DISCOVERY: Duration = Duration::from_millis(100);
/// Each step of connecting to a publisher (its `requestTopic`, the TCP connection, the header
/// exchange) has this long: one that does not answer must not hold the topic's discovery.
const HANDSHAKE: Duration = Duration::from_secs(5);
/// A header or message longer than this is not TCPROS from a sane publisher: the connection is
/// dropped rather than the memory allocated. (An IMU message is about 330 bytes, a fix 120.)
const MAX_MESSAGE: u32 = 1 << 24;

/// What a subscription does with each message and its publisher's caller id.
type Handler<T> = Arc<dyn Fn(T, &str) + Send + Sync>;

/// The connected publishers by their slave API URI; each socket's clone lets `drop` end its reader.
type Connections = Arc<Mutex<HashMap<String, TcpStream>>>;

/// A live subscription; dropping it unregisters it and closes its connections.
pub struct Subscription {
    topic: String,
    stop: Arc<AtomicBool>,
    connections: Connections,
    master: rosrust::api::Master,
}

/// Subscribes to `topic` (resolved as rosrust resolves names: the node's namespace, `from:=to`
/// remappings); `on_message` gets each message with its publisher's caller id, in order per
/// publisher, and may block (that holds the publisher back, nothing is dropped).
pub fn subscribe<T: Message>(topic: &str, on_message: impl Fn(T, &str) + Send + Sync + 'static) -> Result<Subscription, String> {
    let topic = resolve(topic, &rosrust::api::resolve::namespace(), &rosrust::api::resolve::mappings());
    let (name, api) = (rosrust::name(), rosrust::uri());
    let master = rosrust::api::Master::new(&rosrust::api::resolve::master(), &name, &api).map_err(|e| e.to_string())?;
    let publishers = master.register_subscriber(&topic, &T::msg_type()).map_err(|e| format!("the master refused the subscription: {e}"))?;
    let stop = Arc::new(AtomicBool::new(false));
    let connections: Connections = Arc::default();
    let on_message = Arc::new(on_message);
    let (t, s, c) = (topic.clone(), stop.clone(), connections.clone());
    std::thread::Builder::new()
        .name(format!("tcpros {topic}"))
        .spawn(move || {
            let lookup = match rosrust::api::Master::new(&rosrust::api::resolve::master(), &name, &api) {
                Ok(m) => m,
                Err(e) => return log::error!("{t}: cannot reach the master: {e}"),
            };
            let mut uris = publishers;
            // A publisher that cannot be reached is tried every round and reported once.
            let mut reported = std::collections::HashSet::new();
            while !s.load(Ordering::Relaxed) && rosrust::is_ok() {
                // Publishers not yet tried before those that failed: one that does not answer
                // costs its `HANDSHAKE` each round, and must not delay a new one behind it.
                uris.sort_by_key(|u| reported.contains(u));
                for uri in uris {
                    if c.lock().map(|m| m.contains_key(&uri)).unwrap_or(true) {
                        continue;
                    }
                    if let Err(e) = connect::<T>(&name, &t, &uri, &c, &s, on_message.clone()) {
                        if reported.insert(uri.clone()) {
                            log::warn!("{t}: cannot connect to the publisher at {uri}: {e}");
                        }
                    }
                }
                std::thread::sleep(DISCOVERY);
                uris = publisher_apis(&lookup, &t);
            }
        })
        .map_err(|e| format!("cannot start a thread: {e}"))?;
    Ok(Subscription { topic, stop, connections, master })
}

impl Drop for Subscription {
    fn drop(&mut self) {
        // The discovery thread is not joined: it may be within a publisher's `HANDSHAKE`, and it
        // ends by itself once it sees `stop`.
        self.stop.store(true, Ordering::Relaxed);
        if let Ok(m) = self.connections.lock() {
            m.values().for_each(|s| {
                let _ = s.shutdown(Shutdown::Both);
            });
        }
        if let Err(e) = self.master.unregister_subscriber(&self.topic) {
            log::debug!("{}: unregistering: {e}", self.topic);
        }
    }
}

/// `name` resolved in `namespace`, then remapped.
fn resolve(name: &str, namespace: &str, mappings: &[(String, String)]) -> String {
    let absolute = |n: &str| {
        if n.starts_with('/') {
            n.to_string()
        } else {
            format!("/{}/{n}", namespace.trim_matches('/')).replace("//", "/")
        }
    };
    let resolved = absolute(name);
    mappings.iter().find(|(from, _)| absolute(from) == resolved).map(|(_, to)| absolute(to)).unwrap_or(resolved)
}

/// The slave APIs of the topic's publishers now (none when the master cannot say).
fn publisher_apis(master: &rosrust::api::Master, topic: &str) -> Vec<String> {
    let state = match rosrust::state() {
        Ok(s) => s,
        Err(e) => {
            log::debug!("{topic}: no system state from the master: {e}");
            return Vec::new();
        }
    };
    let nodes = state.publishers.into_iter().filter(|t| t.name == topic).flat_map(|t| t.connections);
    nodes.filter_map(|n| master.lookup_node(&n).ok()).collect()
}

/// Asks the publisher at `uri` for a TCPROS connection and starts its reader, which ends with the
/// connection or once `stop` is set.
fn connect<T: Message>(
    name: &str,
    topic: &str,
    uri: &str,
    connections: &Connections,
    stop: &Arc<AtomicBool>,
    on_message: Handler<T>,
) -> Result<(), String> {
    let (host, port) = request_topic(name, topic, uri)?;
    let (mut stream, publisher) = open::<T>(name, topic, &host, port)?;
    let clone = stream.try_clone().map_err(|e| e.to_string())?;
    if let Ok(mut m) = connections.lock() {
        m.insert(uri.to_string(), clone);
    }
    let (t, u, c, stop) = (topic.to_string(), uri.to_string(), connections.clone(), stop.clone());
    let spawned = std::thread::Builder::new().name(format!("tcpros {topic} in")).spawn(move || {
        let (skipped, e) = read_messages::<T>(
            &mut stream,
            &stop,
            |m| on_message(m, &publisher),
            |e, n| {
                if n <= 5 {
                    log::warn!("{t}: a message from {publisher} that does not decode ({e}); skipped");
                }
            },
        );
        log::debug!("{t}: the connection to {publisher} ended ({skipped} undecodable messages skipped): {e}");
        if let Ok(mut m) = c.lock() {
            m.remove(&u);
        }
    });
    spawned.map(|_| ()).map_err(|e| {
        if let Ok(mut m) = connections.lock() {
            m.remove(uri);
        }
        format!("cannot start a reader thread: {e}")
    })
}

/// The publisher's `requestTopic`: the host and port of its TCPROS server for the topic, within
/// `HANDSHAKE` (a publisher that does not answer is tried again at the next discovery round).
fn request_topic(name: &str, topic: &str, uri: &str) -> Result<(String, u16), String> {
    use super::xmlrpc_call::{call, Value};
    let params =
        [Value::Str(name.to_string()), Value::Str(topic.to_string()), Value::Array(vec![Value::Array(vec![Value::Str("TCPROS".into())])])];
    let reply = call(uri, "requestTopic", &params, HANDSHAKE)?;
    // [code, status message, ["TCPROS", host, port]]
    if let Value::Array(reply) = &reply {
        if let [Value::Int(1), _, Value::Array(protocol)] = reply.as_slice() {
            if let [Value::Str(p), Value::Str(host), Value::Int(port)] = protocol.as_slice() {
                if p == "TCPROS" {
                    return u16::try_from(*port).map(|port| (host.clone(), port)).map_err(|_| format!("bad port {port}"));
                }
            }
        }
    }
    Err(format!("requestTopic answered {reply:?}"))
}

/// Opens the TCPROS connection: our header out, the publisher's back (its caller id returned).
fn open<T: Message>(name: &str, topic: &str, host: &str, port: u16) -> Result<(TcpStream, String), String> {
    let mut stream = super::xmlrpc_call::connect(host, port, std::time::Instant::now() + HANDSHAKE)?;
    let fields = [
        ("callerid", name.to_string()),
        ("topic", topic.to_string()),
        ("md5sum", T::md5sum()),
        ("type", T::msg_type()),
        ("message_definition", T::msg_definition()),
        ("tcp_nodelay", "1".to_string()),
    ];
    // The handshake has a time limit; the messages that follow may be far apart.
    stream.set_write_timeout(Some(HANDSHAKE)).map_err(|e| e.to_string())?;
    stream.write_all(&encode_header(&fields)).map_err(|e| e.to_string())?;
    stream.set_read_timeout(Some(HANDSHAKE)).map_err(|e| e.to_string())?;
    let header = decode_header(&read_frame(&mut stream).map_err(|e| format!("no header: {e}"))?)?;
    stream.set_read_timeout(None).map_err(|e| e.to_string())?;
    stream.set_write_timeout(None).map_err(|e| e.to_string())?;
    if let Some(e) = header.get("error") {
        return Err(format!("the publisher refused: {e}"));
    }
    let publisher = header.get("callerid").cloned().unwrap_or_else(|| format!("{host}:{port}"));
    Ok((stream, publisher))
}

/// A TCPROS connection header: its length, then each field's length and `key=value`.
fn encode_header(fields: &[(&str, String)]) -> Vec<u8> {
    let mut body = Vec::new();
    for (k, v) in fields {
        let f = format!("{k}={v}");
        body.extend_from_slice(&(f.len() as u32).to_le_bytes());
        body.extend_from_slice(f.as_bytes());
    }
    let mut out = (body.len() as u32).to_le_bytes().to_vec();
    out.extend(body);
    out
}

fn decode_header(mut body: &[u8]) -> Result<HashMap<String, String>, String> {
    let mut fields = HashMap::new();
    while !body.is_empty() {
        let len = body.get(..4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize).ok_or("a truncated header")?;
        let field = body.get(4..4 + len).ok_or("a truncated header field")?;
        let field = String::from_utf8_lossy(field);
        let (k, v) = field.split_once('=').ok_or_else(|| format!("a header field without '=': {field}"))?;
        fields.insert(k.to_string(), v.to_string());
        body = &body[4 + len..];
    }
    Ok(fields)
}

/// One length-prefixed frame (a header or a message).
fn read_frame(r: &mut impl Read) -> std::io::Result<Vec<u8>> {
    let mut len = [0u8; 4];
    r.read_exact(&mut len)?;
    let len = u32::from_le_bytes(len);
    if len > MAX_MESSAGE {
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidData, format!("a frame of {len} bytes")));
    }
    let mut buf = vec![0u8; len as usize];
    r.read_exact(&mut buf)?;
    Ok(buf)
}

/// Messages off a stream until it ends (its error returned) or `stop` is set: each to `on_message`.
/// Frames are length-prefixed, so one that does not decode is skipped (`on_skip` with the count so
/// far) and the stream goes on; its number then shows as lost (`seq_gaps`).
fn read_messages<T: Message>(
    r: &mut impl Read,
    stop: &AtomicBool,
    mut on_message: impl FnMut(T),
    mut on_skip: impl FnMut(std::io::Error, u64),
) -> (u64, std::io::Error) {
    let mut skipped = 0;
    while !stop.load(Ordering::Relaxed) {
        match read_frame(r) {
            Ok(frame) => match T::decode(&mut std::io::Cursor::new(frame)) {
                Ok(m) => on_message(m),
                Err(e) => {
                    skipped += 1;
                    on_skip(e, skipped);
                }
            },
            Err(e) => return (skipped, e),
        }
    }
    (skipped, std::io::Error::other("stopped"))
}

#[cfg(test)]
fn read_message<T: Message>(r: &mut impl Read) -> std::io::Result<T> {
    let frame = read_frame(r)?;
    T::decode(&mut std::io::Cursor::new(frame))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::msgs::sensor_msgs;
    use rosrust::RosMsg;

    #[test]
    fn names_resolve_in_the_namespace_and_remap() {
        let none: Vec<(String, String)> = Vec::new();
        assert_eq!(resolve("/imu0", "/robot", &none), "/imu0");
        assert_eq!(resolve("imu0", "/robot", &none), "/robot/imu0");
        assert_eq!(resolve("imu0", "", &none), "/imu0");
        let remap = vec![("imu0".to_string(), "/xsens/imu".to_string())];
        assert_eq!(resolve("/imu0", "/", &remap), "/xsens/imu");
        assert_eq!(resolve("/gnss0", "/", &remap), "/gnss0");
    }

    #[test]
    fn a_header_round_trips_and_a_damaged_one_is_an_error() {
        let fields = [("callerid", "/icgvins".to_string()), ("topic", "/imu0".to_string())];
        let bytes = encode_header(&fields);
        let body = read_frame(&mut bytes.as_slice()).unwrap();
        let h = decode_header(&body).unwrap();
        assert_eq!((h["callerid"].as_str(), h["topic"].as_str(), h.len()), ("/icgvins", "/imu0", 2));
        assert!(decode_header(&body[..body.len() - 3]).is_err());
        assert!(decode_header(&[3, 0, 0, 0, b'a', b'b', b'c']).is_err());
    }

    #[test]
    fn messages_come_off_the_stream_in_order_and_a_huge_length_is_refused() {
        let mut stream = Vec::new();
        for seq in [7u32, 8] {
            let mut m = sensor_msgs::Imu::default();
            m.header.seq = seq;
            m.angular_velocity.z = f64::from(seq) * 0.5;
            let mut payload = Vec::new();
            m.encode(&mut payload).unwrap();
            stream.extend_from_slice(&(payload.len() as u32).to_le_bytes());
            stream.extend(payload);
        }
        let mut r = stream.as_slice();
        let a: sensor_msgs::Imu = read_message(&mut r).unwrap();
        let b: sensor_msgs::Imu = read_message(&mut r).unwrap();
        assert_eq!((a.header.seq, b.header.seq, b.angular_velocity.z), (7, 8, 4.0));
        assert!(read_message::<sensor_msgs::Imu>(&mut r).is_err());
        let huge = (MAX_MESSAGE + 1).to_le_bytes();
        let e = read_message::<sensor_msgs::Imu>(&mut huge.as_slice()).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::InvalidData);
    }

    #[test]
    fn a_message_that_does_not_decode_is_skipped_and_the_stream_goes_on() {
        let frame = |seq: u32| {
            let mut m = sensor_msgs::Imu::default();
            m.header.seq = seq;
            let mut payload = Vec::new();
            m.encode(&mut payload).unwrap();
            payload
        };
        let mut stream = Vec::new();
        for payload in [frame(1), frame(2)[..10].to_vec(), frame(3)] {
            stream.extend_from_slice(&(payload.len() as u32).to_le_bytes());
            stream.extend(payload);
        }
        let (mut got, mut skips) = (Vec::new(), Vec::new());
        let (skipped, end) = read_messages::<sensor_msgs::Imu>(
            &mut stream.as_slice(),
            &AtomicBool::new(false),
            |m| got.push(m.header.seq),
            |_, n| skips.push(n),
        );
        assert_eq!((got, skips, skipped), (vec![1, 3], vec![1], 1));
        assert_eq!(end.kind(), std::io::ErrorKind::UnexpectedEof);
    }
}
