//! Debian's headless Chromium (`chromium-headless-shell`, which `.ci/run` installs;
//! WebGL through ANGLE and SwiftShader) for the replay's tests: one launch per page for
//! `--dump-dom` and `--screenshot` ([`browse`]), and a session over the Chrome DevTools
//! Protocol ([`Cdp`]) that clicks, types and reads the page as a user's browser does
//! (mouse and key events through the browser's input pipeline, not calls of the page's
//! handlers).

#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

/// Debian's headless Chromium.
pub fn chromium() -> PathBuf {
    for p in ["/usr/lib/chromium/chromium-headless-shell", "/usr/bin/chromium-headless-shell"] {
        if Path::new(p).is_file() {
            return p.into();
        }
    }
    panic!(
        "chromium-headless-shell is missing: `apt-get install chromium-headless-shell fonts-dejavu-core` \
         (.ci/run installs it)"
    );
}

/// The flags of every launch: headless, software WebGL, a 960 x 640 window, no
/// background traffic, the profile in `profile`.
fn command(profile: &Path) -> Command {
    let mut c = Command::new(chromium());
    c.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--hide-scrollbars",
        "--force-device-scale-factor=1",
        "--window-size=960,640",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
    ]);
    c.arg(format!("--user-data-dir={}", profile.display()));
    c
}

/// Chromium on `page` at `#t=T`: `--dump-dom` (or a screenshot to `png`); returns stdout.
pub fn browse(page: &Path, t: f64, png: Option<&Path>, profile: &Path) -> String {
    let url = format!("file://{}#t={t}", page.display());
    let mut c = command(profile);
    match png {
        Some(p) => c.arg(format!("--screenshot={}", p.display())),
        None => c.arg("--dump-dom"),
    };
    let o = c.arg(&url).output().unwrap();
    assert!(o.status.success(), "chromium on {url}: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// A Chromium driven over the DevTools Protocol: one browser, one page attached in
/// flat mode, commands answered in order. Killed when dropped.
pub struct Cdp {
    child: Child,
    socket: WebSocket<MaybeTlsStream<TcpStream>>,
    next_id: u64,
    session: Option<String>,
}

impl Cdp {
    /// Launches Chromium with a DevTools port of the system's choosing and connects to
    /// the browser's endpoint, which it prints on stderr.
    pub fn launch(profile: &Path) -> Cdp {
        let mut child = command(profile)
            .arg("--remote-debugging-port=0")
            .arg("about:blank")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut stderr = BufReader::new(child.stderr.take().unwrap());
        let mut url = None;
        let mut seen = String::new();
        while url.is_none() {
            let mut line = String::new();
            if stderr.read_line(&mut line).unwrap() == 0 {
                let _ = child.kill();
                panic!("chromium ended before its DevTools endpoint: {seen}");
            }
            url = line.trim().strip_prefix("DevTools listening on ").map(str::to_string);
            seen.push_str(&line);
        }
        // The rest of stderr drained, so that Chromium never blocks on a full pipe.
        std::thread::spawn(move || std::io::copy(&mut stderr, &mut std::io::sink()));
        let (socket, _) = tungstenite::connect(url.unwrap()).unwrap();
        Cdp { child, socket, next_id: 0, session: None }
    }

    /// Calls `method` with `params` (on the attached page, once there is one) and
    /// returns its result; panics with the protocol's error.
    pub fn call(&mut self, method: &str, params: Value) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        let mut message = json!({"id": id, "method": method, "params": params});
        if let Some(s) = &self.session {
            message["sessionId"] = s.clone().into();
        }
        self.socket.send(Message::text(message.to_string())).unwrap();
        loop {
            let reply = self.socket.read().unwrap();
            let Ok(text) = reply.to_text() else { continue };
            let Ok(v) = serde_json::from_str::<Value>(text) else { continue };
            if v["id"] == id {
                assert!(v["error"].is_null(), "{method}: {}", v["error"]);
                return v["result"].clone();
            }
        }
    }

    /// Opens `url` in a new page and attaches to it.
    pub fn open(&mut self, url: &str) {
        let target = self.call("Target.createTarget", json!({"url": url}))["targetId"].clone();
        let session = self.call("Target.attachToTarget", json!({"targetId": target, "flatten": true}));
        self.session = Some(session["sessionId"].as_str().unwrap().to_string());
    }

    /// The value of the page's JavaScript `expression`.
    pub fn eval(&mut self, expression: &str) -> Value {
        let r = self.call("Runtime.evaluate", json!({"expression": expression, "returnByValue": true}));
        assert!(r["exceptionDetails"].is_null(), "{expression}: {}", r["exceptionDetails"]);
        r["result"]["value"].clone()
    }

    /// Waits until `expression` is true on the page (at most `seconds`).
    pub fn wait_for(&mut self, expression: &str, seconds: f64) {
        let start = Instant::now();
        while self.eval(expression) != Value::Bool(true) {
            assert!(start.elapsed().as_secs_f64() < seconds, "{expression} not true within {seconds} s");
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// The centre of the element `id` in the page's pixels and its box `[x, y, width, height]`.
    pub fn element_box(&mut self, id: &str) -> [f64; 4] {
        let r = self.eval(&format!(
            "(() => {{ const r = document.getElementById('{id}').getBoundingClientRect(); \
             return [r.x, r.y, r.width, r.height]; }})()"
        ));
        let v: Vec<f64> = r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        [v[0], v[1], v[2], v[3]]
    }

    /// A left click at `(x, y)`: the mouse pressed and released there.
    pub fn click(&mut self, x: f64, y: f64) {
        for kind in ["mouseMoved", "mousePressed", "mouseReleased"] {
            self.call(
                "Input.dispatchMouseEvent",
                json!({"type": kind, "x": x, "y": y, "button": "left", "buttons": 1, "clickCount": 1}),
            );
        }
    }

    /// A left click at the centre of the element `id`.
    pub fn click_element(&mut self, id: &str) {
        let [x, y, w, h] = self.element_box(id);
        self.click(x + w / 2.0, y + h / 2.0);
    }

    /// The key `key` (a DOM key name such as `ArrowDown`, with its Windows key code
    /// `code`) pressed and released on the focused element.
    pub fn key(&mut self, key: &str, code: u32) {
        for kind in ["keyDown", "keyUp"] {
            self.call(
                "Input.dispatchKeyEvent",
                json!({"type": kind, "key": key, "code": key, "windowsVirtualKeyCode": code}),
            );
        }
    }
}

impl Drop for Cdp {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
