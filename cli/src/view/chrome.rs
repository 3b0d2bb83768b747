//! A headless Chromium driven through the DevTools protocol: just what `quaver view
//! --record` and the view test need (load a page, evaluate script, click, screenshot).

use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use base64::Engine as _;
use serde_json::{json, Value};
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

/// The browser, found as `$QUAVER_CHROMIUM` or the first of the usual names on PATH.
pub fn find() -> Option<PathBuf> {
    if let Some(path) = std::env::var_os("QUAVER_CHROMIUM") {
        return Some(PathBuf::from(path));
    }
    let names = ["chromium", "chromium-browser", "google-chrome", "google-chrome-stable"];
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).flat_map(|dir| names.iter().map(move |n| dir.join(n))).find(|p| p.is_file())
}

pub struct Chrome {
    child: Child,
    socket: WebSocket<MaybeTlsStream<TcpStream>>,
    session: String,
    next_id: u64,
    profile: PathBuf,
}

impl Chrome {
    /// Starts a headless browser with a fresh profile and a `width`×`height` page.
    /// WebGL2 runs on SwiftShader, so no GPU is needed.
    pub fn launch(width: u32, height: u32) -> Result<Self, String> {
        let binary = find().ok_or("no Chromium found: install Debian's `chromium` or set QUAVER_CHROMIUM")?;
        let profile = std::env::temp_dir().join(format!("quaver-chrome-{}-{}", std::process::id(), unique()));
        std::fs::create_dir_all(&profile).map_err(|e| format!("{}: {e}", profile.display()))?;
        let mut child = Command::new(&binary)
            .args([
                "--headless",
                "--no-sandbox",
                "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--disable-quic",
                "--no-first-run",
                "--hide-scrollbars",
                "--remote-debugging-port=0",
                &format!("--window-size={width},{height}"),
                &format!("--user-data-dir={}", profile.display()),
                "about:blank",
            ])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| format!("starting {}: {e}", binary.display()))?;
        let url = devtools_url(&mut child)?;
        let (socket, _) = tungstenite::connect(url.as_str()).map_err(|e| format!("connecting to {url}: {e}"))?;
        let mut chrome = Self { child, socket, session: String::new(), next_id: 0, profile };
        let targets = chrome.call("Target.getTargets", json!({}))?;
        let page = targets["targetInfos"]
            .as_array()
            .and_then(|t| t.iter().find(|t| t["type"] == "page"))
            .and_then(|t| t["targetId"].as_str())
            .ok_or("the browser has no page")?
            .to_string();
        let attached = chrome.call("Target.attachToTarget", json!({ "targetId": page, "flatten": true }))?;
        chrome.session = attached["sessionId"].as_str().ok_or("no session")?.to_string();
        chrome.call("Page.enable", json!({}))?;
        chrome.call("Emulation.setDeviceMetricsOverride", json!({ "width": width, "height": height, "deviceScaleFactor": 1, "mobile": false }))?;
        Ok(chrome)
    }

    /// Sends one command (to the page once attached) and waits for its answer.
    pub fn call(&mut self, method: &str, params: Value) -> Result<Value, String> {
        self.next_id += 1;
        let id = self.next_id;
        let mut message = json!({ "id": id, "method": method, "params": params });
        if !self.session.is_empty() {
            message["sessionId"] = json!(self.session);
        }
        self.socket.send(Message::text(message.to_string())).map_err(|e| format!("{method}: {e}"))?;
        loop {
            let reply = self.socket.read().map_err(|e| format!("{method}: {e}"))?;
            let Message::Text(text) = reply else { continue };
            let value: Value = serde_json::from_str(text.as_str()).map_err(|e| format!("{method}: {e}"))?;
            if value["id"] == id {
                if let Some(error) = value.get("error") {
                    return Err(format!("{method}: {error}"));
                }
                return Ok(value["result"].clone());
            }
        }
    }

    pub fn navigate(&mut self, url: &str) -> Result<(), String> {
        self.call("Page.navigate", json!({ "url": url })).map(drop)
    }

    /// The value of a script expression (promises awaited); a thrown error is an Err.
    pub fn eval(&mut self, expression: &str) -> Result<Value, String> {
        let result = self.call("Runtime.evaluate", json!({ "expression": expression, "returnByValue": true, "awaitPromise": true }))?;
        if let Some(e) = result.get("exceptionDetails") {
            return Err(format!("{expression}: {}", e["exception"]["description"].as_str().unwrap_or("exception")));
        }
        Ok(result["result"]["value"].clone())
    }

    /// Evaluates `expression` until it is true, or fails after `timeout`.
    pub fn wait_for(&mut self, expression: &str, timeout: Duration) -> Result<(), String> {
        let start = Instant::now();
        loop {
            if self.eval(expression)? == Value::Bool(true) {
                return Ok(());
            }
            if start.elapsed() > timeout {
                let error = self.eval("window.quaver && window.quaver.error").unwrap_or(Value::Null);
                return Err(format!("timed out after {timeout:?} waiting for `{expression}` (page error: {error})"));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// A left click at page coordinates, as a user's mouse makes it.
    pub fn click(&mut self, x: f64, y: f64) -> Result<(), String> {
        self.call("Input.dispatchMouseEvent", json!({ "type": "mouseMoved", "x": x, "y": y }))?;
        for kind in ["mousePressed", "mouseReleased"] {
            self.call("Input.dispatchMouseEvent", json!({ "type": kind, "x": x, "y": y, "button": "left", "clickCount": 1 }))?;
        }
        Ok(())
    }

    /// Clicks the centre of the first element matching a CSS selector.
    pub fn click_selector(&mut self, selector: &str) -> Result<(), String> {
        let query = serde_json::to_string(selector).map_err(|e| e.to_string())?;
        let rect = self.eval(&format!(
            "(() => {{ const r = document.querySelector({query}).getBoundingClientRect(); return [r.x + r.width / 2, r.y + r.height / 2]; }})()"
        ))?;
        let (x, y) = (rect[0].as_f64().ok_or("no element")?, rect[1].as_f64().ok_or("no element")?);
        self.click(x, y)
    }

    /// The page as PNG bytes.
    pub fn screenshot(&mut self) -> Result<Vec<u8>, String> {
        let shot = self.call("Page.captureScreenshot", json!({ "format": "png" }))?;
        let data = shot["data"].as_str().ok_or("no screenshot data")?;
        base64::engine::general_purpose::STANDARD.decode(data).map_err(|e| e.to_string())
    }
}

impl Drop for Chrome {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.profile);
    }
}

/// Reads the browser's stderr until it names its DevTools WebSocket.
fn devtools_url(child: &mut Child) -> Result<String, String> {
    let stderr = child.stderr.take().ok_or("no stderr")?;
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut sent = false;
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if !sent {
                if let Some(at) = line.find("ws://") {
                    sent = tx.send(Ok(line[at..].trim().to_string())).is_ok();
                } else {
                    let _ = tx.send(Err(line));
                }
            }
        }
    });
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut said = Vec::new();
    while let Some(left) = deadline.checked_duration_since(Instant::now()) {
        match rx.recv_timeout(left) {
            Ok(Ok(url)) => return Ok(url),
            Ok(Err(line)) => said.push(line),
            Err(_) => break,
        }
    }
    Err(format!("Chromium did not open its DevTools port; it said:\n{}", said.join("\n")))
}

fn unique() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    NEXT.fetch_add(1, Ordering::Relaxed)
}
