//! The page's HTTP: a request head read with httparse, plain GETs answered from memory,
//! and the WebSocket upgrade left to tungstenite.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::Duration;

use super::Shared;

/// Largest request head accepted.
const MAX_HEAD: usize = 8192;

pub(crate) enum Request {
    Get(String),
    /// An upgrade to a WebSocket: the head is still unread, for tungstenite's handshake.
    WebSocket,
}

/// Peeks at the request head (nothing consumed, so tungstenite can read the handshake
/// itself), decides what it asks for, and for a plain GET consumes it.
pub(crate) fn read_request(stream: &TcpStream) -> Result<Request, String> {
    stream.set_read_timeout(Some(Duration::from_secs(10))).map_err(|e| e.to_string())?;
    let mut buf = vec![0u8; MAX_HEAD];
    let mut seen = 0;
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    loop {
        if std::time::Instant::now() > deadline {
            return Err("no complete request head within 10 s".into());
        }
        let n = stream.peek(&mut buf).map_err(|e| format!("reading the request: {e}"))?;
        if n == 0 {
            return Err("connection closed before a request".into());
        }
        let mut headers = [httparse::EMPTY_HEADER; 32];
        let mut request = httparse::Request::new(&mut headers);
        match request.parse(&buf[..n]) {
            Ok(httparse::Status::Complete(head)) => {
                if request.method != Some("GET") {
                    return Err(format!("method {} (only GET is served)", request.method.unwrap_or("?")));
                }
                let path = request.path.unwrap_or("/").to_string();
                let upgrade = request.headers.iter().any(|h| h.name.eq_ignore_ascii_case("upgrade") && h.value.eq_ignore_ascii_case(b"websocket"));
                if upgrade && path.starts_with("/ws") {
                    return Ok(Request::WebSocket);
                }
                let mut head_bytes = vec![0u8; head];
                (&*stream).read_exact(&mut head_bytes).map_err(|e| e.to_string())?;
                return Ok(Request::Get(path));
            }
            Ok(httparse::Status::Partial) if n == MAX_HEAD => return Err(format!("request head over {MAX_HEAD} bytes")),
            Ok(httparse::Status::Partial) if n == seen => std::thread::sleep(Duration::from_millis(5)),
            Ok(httparse::Status::Partial) => seen = n,
            Err(e) => return Err(format!("malformed request: {e}")),
        }
    }
}

/// The page, its scripts and the portrait's data; `/state` reports every connection.
pub(crate) fn serve(stream: TcpStream, shared: &Shared, path: &str) {
    const PAGE: &[u8] = include_bytes!("page/index.html");
    const VIEW: &[u8] = include_bytes!("page/view.js");
    const SHADER: &[u8] = include_bytes!("../../../bindings/shaders/quaver.es3.glsl");
    const THREE: &[u8] = include_bytes!("vendor/three.module.min.js");
    const ORBIT: &[u8] = include_bytes!("vendor/OrbitControls.js");
    let route = path.split('?').next().unwrap_or(path);
    match route {
        "/" | "/index.html" => respond(stream, 200, "text/html; charset=utf-8", PAGE),
        "/view.js" => respond(stream, 200, "text/javascript", VIEW),
        "/quaver.es3.glsl" => respond(stream, 200, "text/plain", SHADER),
        "/three.module.min.js" => respond(stream, 200, "text/javascript", THREE),
        "/OrbitControls.js" => respond(stream, 200, "text/javascript", ORBIT),
        "/portrait.json" => respond(stream, 200, "application/json", shared.meta_json.as_bytes()),
        "/portrait.bin" => respond(stream, 200, "application/octet-stream", &shared.mesh_bin),
        "/state" => {
            let reports = shared.reports.lock().map(|r| r.clone()).unwrap_or_default();
            let json = serde_json::to_vec(&reports).unwrap_or_default();
            respond(stream, 200, "application/json", &json)
        }
        "/favicon.ico" => respond(stream, 204, "text/plain", b""),
        _ => respond(stream, 404, "text/plain", b"not found"),
    }
}

pub(crate) fn respond(mut stream: TcpStream, status: u16, content_type: &str, body: &[u8]) {
    let reason = match status {
        200 => "OK",
        204 => "No Content",
        400 => "Bad Request",
        404 => "Not Found",
        _ => "Service Unavailable",
    };
    let head = format!(
        "HTTP/1.1 {status} {reason}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n",
        body.len()
    );
    // A page that went away mid-response is not the server's problem.
    let _ = stream.write_all(head.as_bytes()).and_then(|()| stream.write_all(body)).and_then(|()| stream.flush());
}
