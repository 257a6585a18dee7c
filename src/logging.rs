//! The `log` facade's one logger: messages go to stderr (`warning: ...`), or, in the ROS node, to
//! rosout through rosrust once it is up (`route_to`). `-v` shows debug messages, `-q` only warnings
//! and errors.
use std::sync::OnceLock;

/// Where messages go instead of stderr: level, text, source file and line.
pub type Sink = fn(log::Level, &str, &str, u32);

static SINK: OnceLock<Sink> = OnceLock::new();

struct Logger;

impl log::Log for Logger {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= log::max_level()
    }

    fn log(&self, r: &log::Record) {
        if !self.enabled(r.metadata()) {
            return;
        }
        let text = r.args().to_string();
        match SINK.get() {
            Some(sink) => sink(r.level(), &text, r.file().unwrap_or(""), r.line().unwrap_or(0)),
            None => match r.level() {
                log::Level::Error => eprintln!("error: {text}"),
                log::Level::Warn => eprintln!("warning: {text}"),
                log::Level::Info => eprintln!("{text}"),
                log::Level::Debug | log::Level::Trace => eprintln!("debug: {text}"),
            },
        }
    }

    fn flush(&self) {}
}

static LOGGER: Logger = Logger;

/// Installs the logger at `level` (once; later calls only change the level).
pub fn init(level: log::LevelFilter) {
    let _ = log::set_logger(&LOGGER);
    log::set_max_level(level);
}

/// From now on messages go to `sink` (the ROS node's rosout); the first call wins.
pub fn route_to(sink: Sink) {
    let _ = SINK.set(sink);
}
