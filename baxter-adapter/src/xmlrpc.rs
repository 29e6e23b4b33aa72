//! One XML-RPC call rosrust does not offer: `publisherUpdate` to our own
//! node's slave API, used after re-registering with a restarted ROS master
//! so that our subscriptions connect to publishers the new master already
//! knows (ROS 1 slave API, wiki.ros.org/ROS/Slave_API).

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::Duration;

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The request body of `publisherUpdate(caller_id, topic, publishers)`.
pub fn publisher_update_body(caller_id: &str, topic: &str, publishers: &[String]) -> String {
    let mut pubs = String::new();
    for p in publishers {
        pubs.push_str(&format!("<value><string>{}</string></value>", escape(p)));
    }
    format!(
        "<?xml version=\"1.0\"?><methodCall><methodName>publisherUpdate</methodName><params>\
         <param><value><string>{}</string></value></param>\
         <param><value><string>{}</string></value></param>\
         <param><value><array><data>{pubs}</data></array></value></param>\
         </params></methodCall>",
        escape(caller_id),
        escape(topic)
    )
}

/// `host:port` and path of an `http://host:port/path` URI.
fn split_uri(uri: &str) -> Option<(&str, &str)> {
    let rest = uri.strip_prefix("http://")?;
    match rest.find('/') {
        Some(i) => Some((&rest[..i], &rest[i..])),
        None => Some((rest, "/")),
    }
}

/// POSTs the call to `uri`; Ok when the server answered HTTP 200.
pub fn publisher_update(
    uri: &str,
    caller_id: &str,
    topic: &str,
    publishers: &[String],
) -> Result<(), String> {
    let (host, path) = split_uri(uri).ok_or_else(|| format!("not an http URI: {uri}"))?;
    let body = publisher_update_body(caller_id, topic, publishers);
    let mut s = TcpStream::connect(host).map_err(|e| format!("{uri}: {e}"))?;
    s.set_read_timeout(Some(Duration::from_secs(2)))
        .map_err(|e| e.to_string())?;
    write!(
        s,
        "POST {path} HTTP/1.0\r\nHost: {host}\r\nContent-Type: text/xml\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .map_err(|e| format!("{uri}: {e}"))?;
    let mut reply = String::new();
    let _ = s.read_to_string(&mut reply);
    let status = reply.lines().next().unwrap_or("");
    if status.contains(" 200") {
        Ok(())
    } else {
        Err(format!("{uri}: publisherUpdate answered {status:?}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn body_and_uri() {
        let b = publisher_update_body("/n", "/t", &["http://a:1/".into(), "http://b<:2/".into()]);
        assert!(b.contains("<methodName>publisherUpdate</methodName>"));
        assert!(b.contains("<string>/n</string>"));
        assert!(b.contains("<value><string>http://a:1/</string></value><value><string>http://b&lt;:2/</string></value>"));
        assert_eq!(
            split_uri("http://127.0.0.1:4242/"),
            Some(("127.0.0.1:4242", "/"))
        );
        assert_eq!(split_uri("http://h:1"), Some(("h:1", "/")));
        assert_eq!(split_uri("ftp://h"), None);
    }
}
