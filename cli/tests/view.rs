//! `quaver view` in a real headless Chromium: the page loads and draws, a click on an
//! excitation button moves the mesh, the player's q after those hits and ticks is what
//! the Rust player gives for the same calls, and bad messages close only their own
//! connection.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use quaver::{Player, Portrait};
use quaver_bake::aligned::AlignedBytes;
use quaver_bake::bake::{bake, BakeOptions};
use quaver_bake::scene::Scene;
use quaver_cli::view::chrome::{self, Chrome};
use quaver_cli::view::{Event, SessionReport};
use tungstenite::Message;

/// The pipeline tests' tiny beam, with radiance transfer on so the page draws AO too.
fn bake_beam(dir: &Path) -> PathBuf {
    let text = include_str!("../../bake/tests/scenes/tiny_beam.toml").replace("[output]\n", "[output]\ntransfer = true\n");
    let scene_path = dir.join("beam.toml");
    std::fs::write(&scene_path, &text).unwrap();
    let scene = Scene::parse(&text, &scene_path).unwrap();
    let portrait = dir.join("beam.qvp");
    bake(&scene, dir, &portrait, BakeOptions { shard: None, quiet: true }).unwrap();
    portrait
}

/// `quaver view` on a free port; the address it printed.
struct ViewServer {
    child: Child,
    addr: String,
}

impl ViewServer {
    fn start(portrait: &Path, max_connections: usize) -> Self {
        let mut child = Command::new(env!("CARGO_BIN_EXE_quaver"))
            .args(["view", portrait.to_str().unwrap(), "--port", "0", "--max-connections", &max_connections.to_string()])
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
        let addr = line.split("http://").nth(1).and_then(|s| s.split('/').next()).unwrap_or_else(|| panic!("no address in {line:?}")).to_string();
        Self { child, addr }
    }

    fn get(&self, path: &str) -> (u16, Vec<u8>) {
        let mut stream = TcpStream::connect(&self.addr).unwrap();
        write!(stream, "GET {path} HTTP/1.1\r\nHost: {}\r\n\r\n", self.addr).unwrap();
        let mut response = Vec::new();
        stream.read_to_end(&mut response).unwrap();
        let head_end = response.windows(4).position(|w| w == b"\r\n\r\n").unwrap() + 4;
        let status = std::str::from_utf8(&response[9..12]).unwrap().parse().unwrap();
        (status, response[head_end..].to_vec())
    }

    fn reports(&self) -> Vec<SessionReport> {
        serde_json::from_slice(&self.get("/state").1).unwrap()
    }
}

impl Drop for ViewServer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Pixels of the canvas (the page right of its 250-pixel panel) that differ by more
/// than a little in any channel, as a fraction.
fn moved_fraction(a: &[u8], b: &[u8]) -> f64 {
    let decode = |png_bytes: &[u8]| {
        let mut reader = png::Decoder::new(std::io::Cursor::new(png_bytes.to_vec())).read_info().unwrap();
        let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut pixels).unwrap();
        (info.width as usize, info.height as usize, info.color_type.samples(), pixels)
    };
    let (w, h, channels, a) = decode(a);
    let (w2, h2, _, b) = decode(b);
    assert_eq!((w, h), (w2, h2));
    let (mut differ, mut total) = (0usize, 0usize);
    for y in 0..h {
        for x in 260..w {
            let at = (y * w + x) * channels;
            total += 1;
            differ += (0..3).any(|c| a[at + c].abs_diff(b[at + c]) > 24) as usize;
        }
    }
    differ as f64 / total as f64
}

/// What the Rust player gives for the calls the server logged.
fn replay(bytes: &[u8], events: &[Event]) -> Vec<f32> {
    let portrait = Portrait::open(bytes).unwrap();
    let mut buffer = vec![0.0; Player::buffer_len(&portrait)];
    let mut player = Player::new(portrait, &mut buffer).unwrap();
    for event in events {
        match *event {
            Event::Excite { excitation, strength } => player.excite_scaled(excitation, strength).unwrap(),
            Event::Advance { dt_s, count } => (0..count).for_each(|_| player.advance(dt_s).unwrap()),
            Event::Reset => player.reset().unwrap(),
            Event::Hit { point, impulse } => {
                player.hit(point, impulse).unwrap();
            }
        }
    }
    player.reduced_state().to_vec()
}

#[test]
fn the_page_plays_the_portrait_through_the_real_player() {
    if chrome::find().is_none() {
        assert!(std::env::var_os("QUAVER_REQUIRE_TOOLS").is_none(), "no Chromium: install Debian's chromium (.ci/run does)");
        eprintln!("skipped: no Chromium (install Debian's chromium, or set QUAVER_CHROMIUM)");
        return;
    }
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("view");
    std::fs::create_dir_all(&dir).unwrap();
    let portrait = bake_beam(&dir);
    let bytes = AlignedBytes::new(&std::fs::read(&portrait).unwrap());
    let server = ViewServer::start(&portrait, 3);
    let meta: serde_json::Value = serde_json::from_slice(&server.get("/portrait.json").1).unwrap();
    assert!(meta["triangle_count"].as_u64().unwrap() > 0 && meta["transfer"].is_object(), "{meta}");

    let mut browser = Chrome::launch(900, 560).unwrap();
    browser.navigate(&format!("http://{}/", server.addr)).unwrap();
    browser.wait_for("window.quaver && window.quaver.drawn > 3 && window.quaver.frames > 3", Duration::from_secs(60)).unwrap();
    assert_eq!(browser.eval("window.quaver.error").unwrap(), serde_json::Value::Null);
    // The overlay's numbers change every tick: keep them out of the pictures.
    browser.eval("document.getElementById('overlay').style.visibility = 'hidden'").unwrap();
    let settle = |b: &mut Chrome| {
        let drawn = b.eval("window.quaver.drawn").unwrap().as_u64().unwrap();
        b.wait_for(&format!("window.quaver.drawn > {}", drawn + 2), Duration::from_secs(10)).unwrap();
    };
    settle(&mut browser);
    let at_rest = browser.screenshot().unwrap();
    settle(&mut browser);
    let still = browser.screenshot().unwrap();
    let noise = moved_fraction(&at_rest, &still);
    assert!(noise < 1e-4, "two frames at rest differ in {:.4} % of the pixels", noise * 100.0);

    browser.click_selector("button[data-excitation='0']").unwrap();
    browser.wait_for("window.quaver.frame.hits === 1 && !window.quaver.frame.at_rest", Duration::from_secs(10)).unwrap();
    // A fifth of a second into the swing.
    let tick = browser.eval("window.quaver.tick").unwrap().as_u64().unwrap();
    browser.wait_for(&format!("window.quaver.tick >= {}", tick + 12), Duration::from_secs(10)).unwrap();
    settle(&mut browser);
    let swinging = browser.screenshot().unwrap();
    std::fs::write(dir.join("swinging.png"), &swinging).unwrap();
    let moved = moved_fraction(&at_rest, &swinging);
    assert!(moved > 2e-3, "the mesh did not move on screen after the hit ({:.4} % of the pixels changed)", moved * 100.0);
    browser.eval("document.getElementById('overlay').style.visibility = 'visible'").unwrap();
    settle(&mut browser);
    std::fs::write(dir.join("view.png"), browser.screenshot().unwrap()).unwrap();

    // Pause, then the server's q must be the Rust player's for the same calls.
    browser.click_selector("#pause").unwrap();
    browser.wait_for("window.quaver.frame.paused", Duration::from_secs(10)).unwrap();
    let reports = server.reports();
    let page = reports.iter().find(|r| r.closed.is_none()).expect("the page's connection");
    assert!(page.paused && !page.truncated);
    assert!(page.events.iter().any(|e| matches!(e, Event::Excite { excitation: 0, .. })), "{:?}", page.events);
    let expected = replay(&bytes, &page.events);
    assert_eq!(page.q.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), expected.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
    let shown: Vec<f32> = serde_json::from_value(browser.eval("window.quaver.frame.q").unwrap()).unwrap();
    assert_eq!(shown.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), expected.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
    assert!(expected.iter().any(|&x| x != 0.0), "the hit left q at rest");

    // A click on the body at rest plays a push there.
    browser.click_selector("#reset").unwrap();
    browser.wait_for("window.quaver.frame.at_rest", Duration::from_secs(10)).unwrap();
    let point = &meta["excitations"][0]["point"];
    assert!(point.is_array(), "the tip has no hit point: {meta}");
    let at = browser.eval(&format!("window.quaver.screenOf({point})")).unwrap();
    browser.click(at[0].as_f64().unwrap(), at[1].as_f64().unwrap()).unwrap();
    let picked = browser.wait_for("window.quaver.frame.hits === 2 && !window.quaver.frame.at_rest", Duration::from_secs(10));
    assert!(
        picked.is_ok(),
        "{picked:?} clicking at {at}: {} {}",
        browser.eval("JSON.stringify(window.quaver.lastPick)").unwrap(),
        browser.eval("JSON.stringify(window.quaver.frame)").unwrap()
    );
    // ... as a game's contact through qv_player_hit, and the page shows the same q.
    let page = server.reports().into_iter().find(|r| r.closed.is_none()).expect("the page's connection");
    assert!(page.events.iter().any(|e| matches!(e, Event::Hit { .. })), "the click was not played as a contact: {:?}", page.events);
    let expected = replay(&bytes, &page.events);
    assert_eq!(page.q.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), expected.iter().map(|x| x.to_bits()).collect::<Vec<_>>());

    // Bad messages close their own connection with a reason; the page plays on.
    let ws_url = format!("ws://{}/ws", server.addr);
    for (message, reason) in [
        (Message::text("not json"), "malformed message"),
        (Message::text(r#"{"hit": 0, "fire": true}"#), "malformed message"),
        (Message::text(r#"{"hit": 0, "strength": -1}"#), "malformed message"),
        (Message::text(r#"{"hit": 4000000000}"#), "malformed message"),
        (Message::text(r#"{"contact": [0, 0, 0]}"#), "malformed message"),
        (Message::text(r#"{"contact": [0, 0, 0], "direction": [0, 0, 0]}"#), "malformed message"),
        (Message::binary(vec![0u8; 16]), "malformed message"),
        (Message::text("x".repeat(64 * 1024)), "oversized message"),
    ] {
        let (mut socket, _) = tungstenite::connect(&ws_url).unwrap();
        socket.send(message).unwrap();
        // The server answers with frames until it reads the message, then closes.
        while socket.read().is_ok() {}
        // The server marks it closed once its place is free again.
        let closed = (0..500).find_map(|_| {
            let closed = server.reports().last().and_then(|r| r.closed.clone());
            closed.or_else(|| {
                std::thread::sleep(Duration::from_millis(10));
                None
            })
        });
        assert!(closed.as_deref().is_some_and(|c| c.starts_with(reason)), "{reason}: {closed:?}");
    }
    // Connections are bounded: the page and two more, then 503.
    let (_a, _) = tungstenite::connect(&ws_url).unwrap();
    let (_b, _) = tungstenite::connect(&ws_url).unwrap();
    match tungstenite::connect(&ws_url) {
        Err(tungstenite::Error::Http(response)) => assert_eq!(response.status(), 503),
        other => panic!("a fourth connection was not refused: {:?}", other.map(|_| ())),
    }
    let tick = browser.eval("window.quaver.tick").unwrap().as_u64().unwrap();
    browser.wait_for(&format!("window.quaver.tick > {}", tick + 5), Duration::from_secs(10)).unwrap();
    assert_eq!(browser.eval("window.quaver.error").unwrap(), serde_json::Value::Null);
    assert_eq!(server.get("/").0, 200);
}
