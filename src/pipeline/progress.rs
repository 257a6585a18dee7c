//! The replay's progress line on a terminal: sim time, share done, speed against real time. Drawn on
//! stderr at most four times a second and only when stderr is a terminal, so logs and tests stay clean.
use std::io::{IsTerminal, Write};
use std::time::Instant;

pub struct Progress {
    enabled: bool,
    wall: Instant,
    last_draw: Option<Instant>,
    t0: f64,
    span: f64,
}

const WIDTH: usize = 30;

impl Progress {
    /// Progress over data from `t0` to `t1` (s, sensor clock).
    pub fn new(t0: f64, t1: f64) -> Self {
        Self { enabled: std::io::stderr().is_terminal(), wall: Instant::now(), last_draw: None, t0, span: (t1 - t0).max(1e-9) }
    }

    pub fn update(&mut self, t: f64, keyframes: usize) {
        if !self.enabled || self.last_draw.map(|d| d.elapsed().as_secs_f64() < 0.25).unwrap_or(false) {
            return;
        }
        self.last_draw = Some(Instant::now());
        let done = ((t - self.t0) / self.span).clamp(0.0, 1.0);
        let filled = (done * WIDTH as f64).round() as usize;
        let speed = (t - self.t0) / self.wall.elapsed().as_secs_f64().max(1e-9);
        let bar: String = "#".repeat(filled) + &".".repeat(WIDTH - filled);
        eprint!("\r[{bar}] {:7.1} / {:.1} s  {speed:5.1}x real time  {keyframes} nodes ", t - self.t0, self.span);
        let _ = std::io::stderr().flush();
    }

    /// Ends the line so that what follows starts on its own.
    pub fn finish(&mut self) {
        if self.enabled && self.last_draw.is_some() {
            eprintln!();
        }
    }
}
