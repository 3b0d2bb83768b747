//! One page connection: a WebSocket, a player ticked at a fixed rate, and the log of
//! every call made on the player (which `/state` reports, so a test can replay it).

use std::net::TcpStream;
use std::time::{Duration, Instant};

use quaver::{Player, Portrait};
use quaver_bake::synthetic::SplitMix;
use serde::{Deserialize, Serialize};
use tungstenite::protocol::WebSocketConfig;
use tungstenite::{Message, WebSocket};

use super::mesh::label;
use super::Shared;

/// Entries of a connection's log before it stops recording (it keeps playing).
const MAX_EVENTS: usize = 100_000;
/// Reports of closed connections kept for `/state`, newest last.
const KEPT_CLOSED: usize = 32;
/// Single steps one message may ask for.
const MAX_STEPS: u32 = 600;
/// Hits per second the hammer may fire.
const MAX_HAMMER_HZ: f32 = 60.0;

/// A call made on a connection's player, in order.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum Event {
    Excite {
        excitation: u32,
        strength: f32,
    },
    /// `count` consecutive `advance(dt_s)`.
    Advance {
        dt_s: f32,
        count: u32,
    },
    /// A fresh player at rest.
    Reset,
    /// A click on the body: `Player::hit` with this contact point and impulse.
    Hit {
        point: [f32; 3],
        impulse: [f32; 3],
    },
}

/// What `/state` says of one connection.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct SessionReport {
    pub id: usize,
    pub ticks: u64,
    pub paused: bool,
    pub q: Vec<f32>,
    pub events: Vec<Event>,
    /// The log stopped at `MAX_EVENTS` entries.
    pub truncated: bool,
    /// Why the connection ended; `None` while open.
    pub closed: Option<String>,
}

impl SessionReport {
    fn log(&mut self, event: Event) {
        if self.truncated {
            return;
        }
        if let (Event::Advance { dt_s, count }, Some(Event::Advance { dt_s: last, count: n })) = (&event, self.events.last_mut()) {
            if dt_s.to_bits() == last.to_bits() {
                *n += count;
                return;
            }
        }
        if self.events.len() == MAX_EVENTS {
            self.truncated = true;
            return;
        }
        self.events.push(event);
    }
}

/// What a page may send; any other field, or anything that is not one JSON object of
/// these, closes the connection.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct Command {
    hit: Option<u32>,
    strength: Option<f32>,
    /// A click on the body: where (the portrait's frame) and the view ray's direction.
    contact: Option<[f32; 3]>,
    direction: Option<[f32; 3]>,
    pause: Option<bool>,
    step: Option<u32>,
    scale: Option<f32>,
    hammer: Option<f32>,
    reset: Option<bool>,
}

/// What the page sees each tick.
#[derive(Serialize)]
struct Frame<'a> {
    tick: u64,
    q: &'a [f32],
    c: &'a [f32],
    irf: Option<u32>,
    force: u32,
    local_time_s: f32,
    at_rest: bool,
    paused: bool,
    scale: f32,
    hammer_hz: f32,
    lookup_us: f64,
    frame_us: f64,
    bounds: Option<[f32; 6]>,
    note: &'a str,
    hits: u64,
    /// Player time advanced since the connection opened, in seconds.
    played_s: f64,
}

struct Controls {
    paused: bool,
    scale: f32,
    hammer_hz: f32,
    lookup_us: f64,
    frame_us: f64,
    note: String,
    hits: u64,
    played_s: f64,
}

/// Serves one connection until it closes; returns why.
pub(crate) fn run(stream: TcpStream, shared: &Shared, id: usize) -> String {
    let config = WebSocketConfig::default().max_message_size(Some(shared.options.max_message_bytes)).max_frame_size(Some(shared.options.max_message_bytes));
    let mut ws = match tungstenite::accept_with_config(stream, Some(config)) {
        Ok(ws) => ws,
        Err(e) => return format!("handshake failed: {e}"),
    };
    match shared.reports.lock() {
        Ok(mut reports) => reports.push(SessionReport { id, ..SessionReport::default() }),
        Err(_) => return "the report table is poisoned".into(),
    }
    let reason = play(&mut ws, shared, id);
    let _ = ws.close(None);
    let _ = ws.flush();
    reason
}

/// Marks connection `id` closed in `/state`, once its place among the open connections
/// is free (so a client that sees it closed can connect again).
pub(crate) fn finish(shared: &Shared, id: usize, reason: &str) {
    with_report(shared, id, |report| report.closed = Some(reason.to_string()));
    if let Ok(mut reports) = shared.reports.lock() {
        // Forget the oldest closed connections beyond a few.
        let mut closed = reports.iter().filter(|r| r.closed.is_some()).count();
        reports.retain(|r| {
            let forget = r.closed.is_some() && closed > KEPT_CLOSED;
            closed -= forget as usize;
            !forget
        });
    }
}

/// Runs `f` on connection `id`'s report.
fn with_report(shared: &Shared, id: usize, f: impl FnOnce(&mut SessionReport)) {
    if let Ok(mut reports) = shared.reports.lock() {
        if let Some(report) = reports.iter_mut().find(|r| r.id == id) {
            f(report);
        }
    }
}

fn play(ws: &mut WebSocket<TcpStream>, shared: &Shared, id: usize) -> String {
    let portrait = match Portrait::open(&shared.bytes) {
        Ok(p) => p,
        Err(s) => return format!("portrait: {s}"),
    };
    let mut buffer = vec![0.0f32; Player::buffer_len(&portrait)];
    let mut player = match Player::new(portrait, &mut buffer) {
        Ok(p) => p,
        Err(s) => return format!("player: {s}"),
    };
    let excitations = portrait.meta().excitation_count;
    let transfer_rank = portrait.transfer().map_or(0, |t| t.rank as usize);
    let mut c = vec![0.0f32; transfer_rank];
    let dt = 1.0 / shared.options.tick_hz;
    let tick = Duration::from_secs_f64(dt);
    let mut rng = SplitMix(0x5EED_0000 + id as u64);
    let mut controls = Controls { paused: false, scale: 1.0, hammer_hz: 0.0, lookup_us: 0.0, frame_us: 0.0, note: String::new(), hits: 0, played_s: 0.0 };
    let mut next = Instant::now();
    let mut ticks = 0u64;
    loop {
        // Messages until the tick is due.
        loop {
            let now = Instant::now();
            if now >= next {
                break;
            }
            if ws.get_mut().set_read_timeout(Some(next - now)).is_err() {
                return "socket error".into();
            }
            match ws.read() {
                Ok(Message::Text(text)) => {
                    let command: Command = match serde_json::from_str(text.as_str()) {
                        Ok(c) => c,
                        Err(e) => return format!("malformed message ({e})"),
                    };
                    if let Err(reason) = apply(&command, &mut player, &mut controls, shared, id, excitations, dt as f32) {
                        return reason;
                    }
                }
                Ok(Message::Binary(_)) => return "malformed message (binary; the page sends JSON text)".into(),
                Ok(Message::Close(_)) => return "the page closed it".into(),
                Ok(_) => {}
                Err(tungstenite::Error::Io(e)) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => break,
                Err(tungstenite::Error::ConnectionClosed | tungstenite::Error::AlreadyClosed) => return "the page went away".into(),
                Err(tungstenite::Error::Capacity(e)) => return format!("oversized message ({e})"),
                Err(e) => return format!("connection error ({e})"),
            }
        }
        next += tick;
        let now = Instant::now();
        if now > next + 4 * tick {
            // Fell behind (a stalled socket, a suspended process): drop the missed ticks.
            next = now + tick;
        }
        ticks += 1;
        controls.frame_us = 0.0;
        if !controls.paused && controls.hammer_hz > 0.0 && rng.unit() < (controls.hammer_hz as f64) * dt {
            let e = (rng.next_u64() % excitations as u64) as u32;
            let strength = portrait.strength_range(e).map_or(1.0, |(lo, hi)| lo + (hi - lo) * rng.unit() as f32);
            if let Err(reason) = hit(&mut player, &mut controls, shared, id, e, strength) {
                return reason;
            }
        }
        if !controls.paused {
            if let Err(reason) = advance(&mut player, &mut controls, shared, id, dt as f32, 1) {
                return reason;
            }
        }
        let started = Instant::now();
        if transfer_rank > 0 && player.transfer_coordinates(&mut c).is_err() {
            return "transfer coordinates failed".into();
        }
        let bounds = player.bounds().ok();
        controls.frame_us += started.elapsed().as_secs_f64() * 1e6;
        let state = player.state();
        let frame = Frame {
            tick: ticks,
            q: player.reduced_state(),
            c: &c,
            irf: state.irf(),
            force: state.force(),
            local_time_s: state.local_time_s(),
            at_rest: player.is_at_rest(),
            paused: controls.paused,
            scale: controls.scale,
            hammer_hz: controls.hammer_hz,
            lookup_us: controls.lookup_us,
            frame_us: controls.frame_us,
            bounds,
            note: &controls.note,
            hits: controls.hits,
            played_s: controls.played_s,
        };
        let text = serde_json::to_string(&frame).unwrap_or_default();
        with_report(shared, id, |report| {
            report.ticks = ticks;
            report.paused = controls.paused;
            report.q.clear();
            report.q.extend_from_slice(player.reduced_state());
        });
        if let Err(e) = ws.send(Message::text(text)) {
            return format!("sending failed ({e})");
        }
    }
}

fn apply(command: &Command, player: &mut Player<'_, '_>, controls: &mut Controls, shared: &Shared, id: usize, excitations: u32, dt: f32) -> Result<(), String> {
    if let Some(paused) = command.pause {
        controls.paused = paused;
    }
    if let Some(scale) = command.scale {
        if !(0.1..=2.0).contains(&scale) {
            return Err(format!("malformed message (scale {scale} outside 0.1–2)"));
        }
        controls.scale = scale;
    }
    if let Some(rate) = command.hammer {
        if !(0.0..=MAX_HAMMER_HZ).contains(&rate) {
            return Err(format!("malformed message (hammer {rate} Hz outside 0–{MAX_HAMMER_HZ})"));
        }
        controls.hammer_hz = rate;
    }
    if command.reset == Some(true) {
        player.reset().map_err(|s| format!("reset: {s}"))?;
        log(shared, id, Event::Reset);
    }
    if let Some(e) = command.hit {
        if e >= excitations {
            return Err(format!("malformed message (excitation {e}; the portrait has {excitations})"));
        }
        hit(player, controls, shared, id, e, command.strength.unwrap_or(1.0))?;
    } else if let Some(point) = command.contact {
        let direction = command.direction.ok_or("malformed message (contact without direction)")?;
        let strength = command.strength.unwrap_or(1.0);
        if !(point.iter().chain(&direction).all(|x| x.is_finite()) && direction.iter().any(|&d| d != 0.0) && strength.is_finite() && strength > 0.0) {
            return Err(format!("malformed message (contact at {point:?} along {direction:?}, strength {strength})"));
        }
        contact(player, controls, shared, id, point, direction, strength);
    } else if command.strength.is_some() || command.direction.is_some() {
        return Err("malformed message (strength or direction without hit or contact)".into());
    }
    if let Some(steps) = command.step {
        if steps > MAX_STEPS {
            return Err(format!("malformed message (step {steps} over {MAX_STEPS})"));
        }
        advance(player, controls, shared, id, dt, steps)?;
    }
    Ok(())
}

fn hit(player: &mut Player<'_, '_>, controls: &mut Controls, shared: &Shared, id: usize, e: u32, strength: f32) -> Result<(), String> {
    let started = Instant::now();
    match player.excite_scaled(e, strength) {
        Ok(()) => {
            controls.lookup_us = started.elapsed().as_secs_f64() * 1e6;
            controls.hits += 1;
            controls.note = match player.portrait().strength_range(e) {
                Some((lo, hi)) if strength < lo || strength > hi => format!("strength {strength} clamped to the baked {lo}–{hi}"),
                None if strength != 1.0 => format!("strength {strength} played as 1 (no strengths baked for this excitation)"),
                _ => String::new(),
            };
            log(shared, id, Event::Excite { excitation: e, strength });
            Ok(())
        }
        // A strength the player refuses is the page's mistake, not the server's.
        Err(s) => Err(format!("malformed message (excite {e} at strength {strength}: {s})")),
    }
}

/// A click on the body as a game's contact: a push at `point` along `direction` (the view
/// ray) with the momentum of the excitation landing nearest the point, times `strength`,
/// played by `Player::hit`; where no excitation pushes along the view there, along that
/// excitation's own direction. The note says what was played, or that nothing reaches.
fn contact(player: &mut Player<'_, '_>, controls: &mut Controls, shared: &Shared, id: usize, point: [f32; 3], direction: [f32; 3], strength: f32) {
    let portrait = player.portrait();
    let distance = |c: [f32; 3]| (0..3).map(|a| (c[a] - point[a]).powi(2)).sum::<f32>();
    let nearest = (0..portrait.meta().excitation_count)
        .filter_map(|e| portrait.landing(e).map(|l| (label(portrait, e), l)))
        .min_by(|a, b| distance(a.1.center).total_cmp(&distance(b.1.center)));
    let Some((name, landing)) = nearest else {
        controls.note = "this portrait has no landings (HITS): use the buttons".into();
        return;
    };
    let length = direction.iter().map(|d| d * d).sum::<f32>().sqrt();
    let momentum = landing.momentum_n_s * strength;
    let along_view = direction.map(|d| d / length * momentum);
    let started = Instant::now();
    let (impulse, played, how) = match player.hit(point, along_view) {
        Err(quaver::Status::QV_ERROR_NOT_FOUND) => {
            let own = landing.direction.map(|d| d * momentum);
            (own, player.hit(point, own), format!(" (nothing pushes along the view there: along {name}'s own direction)"))
        }
        other => (along_view, other, String::new()),
    };
    controls.lookup_us = started.elapsed().as_secs_f64() * 1e6;
    controls.note = match played {
        Ok(chosen) => {
            controls.hits += 1;
            log(shared, id, Event::Hit { point, impulse });
            let what = match chosen.choice {
                quaver::hit::Choice::Excite { excitation, .. } => label(player.portrait(), excitation),
                quaver::hit::Choice::Scaled { excitation, strength } => format!("{} at strength {strength:.2}", label(player.portrait(), excitation)),
                quaver::hit::Choice::Mix { a, b, weight } => format!("{} and {} mixed {weight:.2}", label(player.portrait(), a), label(player.portrait(), b)),
            };
            format!("played {what}{how}")
        }
        Err(s) => format!("no excitation plays a push there ({s})"),
    };
}

fn advance(player: &mut Player<'_, '_>, controls: &mut Controls, shared: &Shared, id: usize, dt: f32, count: u32) -> Result<(), String> {
    let dt = dt * controls.scale;
    let started = Instant::now();
    for _ in 0..count {
        player.advance(dt).map_err(|s| format!("advance: {s}"))?;
    }
    controls.frame_us += started.elapsed().as_secs_f64() * 1e6 / count.max(1) as f64;
    controls.played_s += dt as f64 * count as f64;
    if count > 0 {
        log(shared, id, Event::Advance { dt_s: dt, count });
    }
    Ok(())
}

fn log(shared: &Shared, id: usize, event: Event) {
    with_report(shared, id, |report| report.log(event));
}
