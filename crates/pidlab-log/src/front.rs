//! The live view's public port (feature `live`): a small front before the `foxglove` crate's
//! WebSocket server, which listens on a loopback port of its own.
//!
//! Two things the SDK's server does not say the way a user needs, and which this front does:
//! - a client that offers none of the served subprotocols (say only the older
//!   `foxglove.websocket.v1`) is refused with HTTP 400 and a body naming the subprotocols that
//!   are served and those it offered (the SDK answers "Missing expected sec-websocket-protocol
//!   header" even when the header was sent);
//! - the server's closing frame carries the status 1000 (normal closure): the SDK sends a Close
//!   frame without a status when it stops, which a client reports as 1005 ("no status").
//!
//! Everything else passes through byte for byte, in both directions, one thread each.

use std::io::{self, Read, Write};
use std::net::{Shutdown, TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

/// The WebSocket subprotocols the `foxglove` crate's server negotiates.
pub const SERVED_SUBPROTOCOLS: [&str; 2] = ["foxglove.sdk.v1", "foxglove.sdk.v1.1"];

/// The largest HTTP upgrade request read before refusing the connection. bytes.
const MAX_REQUEST: usize = 64 * 1024;

/// The public port's listener, passing each connection to the server on `backend`.
pub(crate) struct Front {
    stop: Arc<AtomicBool>,
    accept: Option<JoinHandle<()>>,
}

impl Front {
    /// Listens on 127.0.0.1:`port` and passes connections to 127.0.0.1:`backend`.
    pub(crate) fn start(port: u16, backend: u16) -> io::Result<Self> {
        let listener = TcpListener::bind(("127.0.0.1", port))?;
        listener.set_nonblocking(true)?;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let accept = std::thread::Builder::new()
            .name("pidlab-live-front".into())
            .spawn(move || {
                while !flag.load(Ordering::SeqCst) {
                    match listener.accept() {
                        Ok((client, _)) => {
                            let _ = std::thread::Builder::new()
                                .name("pidlab-live-conn".into())
                                .spawn(move || {
                                    let _ = serve(client, backend);
                                });
                        }
                        Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                            std::thread::sleep(Duration::from_millis(20));
                        }
                        Err(_) => std::thread::sleep(Duration::from_millis(20)),
                    }
                }
            })?;
        Ok(Self {
            stop,
            accept: Some(accept),
        })
    }

    /// Stops accepting (connections already passed on end when the server closes them).
    pub(crate) fn stop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(h) = self.accept.take() {
            let _ = h.join();
        }
    }
}

impl Drop for Front {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The subprotocols a request offers (`Sec-WebSocket-Protocol`, any case, comma-separated,
/// over one or more header lines).
pub fn offered_subprotocols(request: &str) -> Vec<String> {
    request
        .lines()
        .skip(1)
        .filter_map(|l| l.split_once(':'))
        .filter(|(k, _)| k.trim().eq_ignore_ascii_case("sec-websocket-protocol"))
        .flat_map(|(_, v)| v.split(','))
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect()
}

/// The refusal sent to a client that offers no served subprotocol.
pub fn refusal(offered: &[String]) -> String {
    let offered = if offered.is_empty() {
        "none (no Sec-WebSocket-Protocol header)".to_string()
    } else {
        offered.join(", ")
    };
    let body = format!(
        "pidlab's live view serves the WebSocket subprotocols {} (Foxglove's SDK protocol, \
         offered by current Foxglove and Lichtblick releases); this client offered: {offered}\n",
        SERVED_SUBPROTOCOLS.join(" and ")
    );
    format!(
        "HTTP/1.1 400 Bad Request\r\nContent-Type: text/plain; charset=utf-8\r\n\
         Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
}

fn serve(mut client: TcpStream, backend: u16) -> io::Result<()> {
    client.set_nonblocking(false)?;
    client.set_read_timeout(Some(Duration::from_secs(10)))?;
    let mut request = Vec::new();
    let mut buf = [0u8; 4096];
    while !request.windows(4).any(|w| w == b"\r\n\r\n") {
        let n = client.read(&mut buf)?;
        if n == 0 || request.len() + n > MAX_REQUEST {
            return Ok(());
        }
        request.extend_from_slice(&buf[..n]);
    }
    client.set_read_timeout(None)?;
    let head = String::from_utf8_lossy(&request).to_string();
    let offered = offered_subprotocols(&head);
    if !offered
        .iter()
        .any(|o| SERVED_SUBPROTOCOLS.contains(&o.as_str()))
    {
        client.write_all(refusal(&offered).as_bytes())?;
        let _ = client.shutdown(Shutdown::Both);
        return Ok(());
    }
    let mut server = TcpStream::connect(("127.0.0.1", backend))?;
    server.set_nodelay(true)?;
    client.set_nodelay(true)?;
    server.write_all(&request)?;
    let (mut c_in, mut s_out) = (client.try_clone()?, server.try_clone()?);
    let upstream = std::thread::spawn(move || {
        let _ = io::copy(&mut c_in, &mut s_out);
        let _ = s_out.shutdown(Shutdown::Write);
    });
    let mut rewrite = CloseStatus::default();
    let mut out = Vec::new();
    loop {
        let n = match server.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => n,
        };
        out.clear();
        rewrite.feed(&buf[..n], &mut out);
        if client.write_all(&out).is_err() {
            break;
        }
    }
    let _ = client.shutdown(Shutdown::Both);
    let _ = upstream.join();
    Ok(())
}

/// Rewrites the server's stream (an HTTP response, then WebSocket frames, unmasked as a
/// server's are): a Close frame without a status becomes a Close frame with status 1000;
/// every other byte passes unchanged.
#[derive(Debug, Default)]
pub struct CloseStatus {
    /// Past the HTTP response's blank line.
    in_frames: bool,
    /// The last bytes of the HTTP response seen (to find its end across reads).
    http_tail: Vec<u8>,
    /// A frame header being collected.
    header: Vec<u8>,
    /// Payload bytes of the current frame still to pass.
    payload_left: u64,
}

impl CloseStatus {
    /// Passes `input` to `out`, rewritten.
    pub fn feed(&mut self, mut input: &[u8], out: &mut Vec<u8>) {
        if !self.in_frames {
            // Find the end of the response's head, possibly split across reads.
            let start = self.http_tail.len();
            self.http_tail.extend_from_slice(input);
            match self.http_tail.windows(4).position(|w| w == b"\r\n\r\n") {
                Some(k) => {
                    let used = k + 4 - start;
                    out.extend_from_slice(&input[..used]);
                    input = &input[used..];
                    self.in_frames = true;
                    self.http_tail.clear();
                }
                None => {
                    out.extend_from_slice(input);
                    let keep = self.http_tail.len().saturating_sub(3);
                    self.http_tail.drain(..keep);
                    return;
                }
            }
        }
        while !input.is_empty() {
            if self.payload_left > 0 {
                let n = (self.payload_left.min(input.len() as u64)) as usize;
                out.extend_from_slice(&input[..n]);
                self.payload_left -= n as u64;
                input = &input[n..];
                continue;
            }
            self.header.push(input[0]);
            input = &input[1..];
            if let Some(len) = header_complete(&self.header) {
                let (b0, b1) = (self.header[0], self.header[1]);
                if b0 & 0x0f == 0x8 && b1 == 0x00 {
                    // Close, unmasked, no payload: status 1000, big-endian.
                    out.extend_from_slice(&[b0, 0x02, 0x03, 0xe8]);
                } else {
                    out.extend_from_slice(&self.header);
                }
                self.header.clear();
                self.payload_left = len;
            }
        }
    }
}

/// The payload length once `h` holds a whole frame header (RFC 6455 §5.2), else None.
fn header_complete(h: &[u8]) -> Option<u64> {
    if h.len() < 2 {
        return None;
    }
    let masked = h[1] & 0x80 != 0;
    let len7 = u64::from(h[1] & 0x7f);
    let ext = match len7 {
        126 => 2,
        127 => 8,
        _ => 0,
    };
    let need = 2 + ext + if masked { 4 } else { 0 };
    if h.len() < need {
        return None;
    }
    Some(match ext {
        0 => len7,
        2 => u64::from(u16::from_be_bytes([h[2], h[3]])),
        _ => u64::from_be_bytes([h[2], h[3], h[4], h[5], h[6], h[7], h[8], h[9]]),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_close_gets_status_1000_and_everything_else_passes() {
        let head = b"HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\n\r\n";
        // A text frame "hi", a binary frame of 300 bytes (16-bit length), then Close(None).
        let mut stream = head.to_vec();
        stream.extend_from_slice(&[0x81, 0x02, b'h', b'i']);
        stream.extend_from_slice(&[0x82, 126, 0x01, 0x2c]);
        stream.extend(std::iter::repeat_n(0x88u8, 300)); // payload bytes that look like Close
        stream.extend_from_slice(&[0x88, 0x00]);
        let mut expected = stream[..stream.len() - 2].to_vec();
        expected.extend_from_slice(&[0x88, 0x02, 0x03, 0xe8]);
        // Fed whole, and fed one byte at a time (reads split anywhere).
        for chunk in [stream.len(), 1, 7] {
            let mut r = CloseStatus::default();
            let mut out = Vec::new();
            for c in stream.chunks(chunk) {
                r.feed(c, &mut out);
            }
            assert_eq!(out, expected, "chunk {chunk}");
        }
        // A Close that has a status passes as it is.
        let mut r = CloseStatus::default();
        let mut out = Vec::new();
        let mut s = head.to_vec();
        s.extend_from_slice(&[0x88, 0x02, 0x03, 0xe9]);
        r.feed(&s, &mut out);
        assert_eq!(out, s);
    }

    #[test]
    fn a_client_without_a_served_subprotocol_is_told_which_are_served() {
        let req =
            "GET / HTTP/1.1\r\nHost: x\r\nsec-websocket-protocol: foxglove.websocket.v1\r\n\r\n";
        let offered = offered_subprotocols(req);
        assert_eq!(offered, vec!["foxglove.websocket.v1".to_string()]);
        let r = refusal(&offered);
        assert!(r.starts_with("HTTP/1.1 400"));
        assert!(r.contains("foxglove.sdk.v1 and foxglove.sdk.v1.1"), "{r}");
        assert!(
            r.contains("this client offered: foxglove.websocket.v1"),
            "{r}"
        );
        let req = "GET / HTTP/1.1\r\nSec-WebSocket-Protocol: a, foxglove.sdk.v1.1\r\n\r\n";
        assert_eq!(offered_subprotocols(req), vec!["a", "foxglove.sdk.v1.1"]);
        assert!(refusal(&[]).contains("none (no Sec-WebSocket-Protocol header)"));
    }
}
