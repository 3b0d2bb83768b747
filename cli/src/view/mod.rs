//! `quaver view`: a local web page that plays a portrait through the real player.
//!
//! The server holds the portrait's bytes; every page connection (a WebSocket) gets its
//! own [`quaver::Player`], ticked at a fixed rate on the server, and receives only q (and
//! the transfer coordinates and bounds) per tick. The page fetches p_rest, U, the
//! triangles and the transfer basis once and reconstructs on the GPU with
//! `bindings/shaders/quaver.es3.glsl`, as an engine would.

pub mod chrome;
mod http;
mod mesh;
pub mod record;
mod session;

use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use quaver::Portrait;
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::error::{self, Error};
use quaver_bake::scene::Scene;

pub use session::{Event, SessionReport};

/// How `quaver view` serves.
#[derive(Clone, Debug)]
pub struct Options {
    /// Interface to listen on: 127.0.0.1 unless the user names another.
    pub host: String,
    /// 0 picks a free port.
    pub port: u16,
    /// Page connections served at once; more are refused with 503.
    pub max_connections: usize,
    /// Player ticks per second.
    pub tick_hz: f64,
    /// Largest message a page may send, in bytes.
    pub max_message_bytes: usize,
}

impl Default for Options {
    fn default() -> Self {
        Self { host: "127.0.0.1".into(), port: 8642, max_connections: 8, tick_hz: 60.0, max_message_bytes: 4096 }
    }
}

/// What every connection shares: the portrait and what the page fetches once.
pub(crate) struct Shared {
    pub bytes: AlignedBytes,
    pub meta_json: String,
    pub mesh_bin: Vec<u8>,
    pub options: Options,
    pub live: AtomicUsize,
    pub next_id: AtomicUsize,
    /// The latest report of every connection, open or closed, by id.
    pub reports: Mutex<Vec<SessionReport>>,
}

/// A running server.
pub struct Server {
    listener: TcpListener,
    shared: Arc<Shared>,
}

impl Server {
    /// Opens the portrait (and the scene beside it, for obstacles) and binds the socket.
    pub fn bind(portrait: &Path, scene: Option<&Path>, options: Options) -> Result<Self, Error> {
        let bytes = AlignedBytes::new(&error::read(portrait)?);
        let opened = Portrait::open(&bytes).map_err(|s| Error::player(portrait.display().to_string(), s))?;
        let scene = match (scene, portrait.with_extension("toml")) {
            (Some(named), _) => Some(Scene::load(named)?),
            // The scene beside the portrait only adds obstacles and the up axis: one that
            // does not load is a warning, not a reason to refuse the portrait.
            (None, beside) if beside.is_file() => Scene::load(&beside).map_err(|e| eprintln!("warning: no obstacles: {e}")).ok(),
            (None, _) => None,
        };
        let (meta_json, mesh_bin) = mesh::describe(&opened, scene.as_ref(), &options);
        let addr = format!("{}:{}", options.host, options.port);
        let listener = TcpListener::bind(&addr).map_err(|e| Error::io(&addr, e))?;
        let shared =
            Arc::new(Shared { bytes, meta_json, mesh_bin, options, live: AtomicUsize::new(0), next_id: AtomicUsize::new(0), reports: Mutex::new(Vec::new()) });
        Ok(Self { listener, shared })
    }

    pub fn local_addr(&self) -> SocketAddr {
        self.listener.local_addr().unwrap_or_else(|_| SocketAddr::from(([127, 0, 0, 1], 0)))
    }

    /// Serves until the process ends: one thread per TCP connection.
    pub fn run(self) {
        for stream in self.listener.incoming() {
            let Ok(stream) = stream else { continue };
            let shared = Arc::clone(&self.shared);
            std::thread::spawn(move || connection(stream, &shared));
        }
    }
}

fn connection(stream: TcpStream, shared: &Shared) {
    let peer = stream.peer_addr().map(|a| a.to_string()).unwrap_or_default();
    match http::read_request(&stream) {
        Ok(http::Request::WebSocket) => {
            if shared.live.fetch_add(1, Ordering::SeqCst) >= shared.options.max_connections {
                shared.live.fetch_sub(1, Ordering::SeqCst);
                eprintln!("view: {peer}: refused, {} page connections already open (--max-connections)", shared.options.max_connections);
                http::respond(stream, 503, "text/plain", b"too many page connections");
                return;
            }
            let id = shared.next_id.fetch_add(1, Ordering::SeqCst);
            eprintln!("view: {peer}: page connection {id} opened");
            let reason = session::run(stream, shared, id);
            eprintln!("view: {peer}: page connection {id} closed: {reason}");
            shared.live.fetch_sub(1, Ordering::SeqCst);
            session::finish(shared, id, &reason);
        }
        Ok(http::Request::Get(path)) => http::serve(stream, shared, &path),
        Err(reason) => {
            eprintln!("view: {peer}: bad request: {reason}");
            http::respond(stream, 400, "text/plain", reason.as_bytes());
        }
    }
}
