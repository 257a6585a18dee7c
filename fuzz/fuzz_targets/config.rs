//! The config parser and its validation, and the estimator options built from what it accepts: any
//! YAML gives a config or a one-line error naming the field.
#![no_main]
use icgvins::config::{Config, Mode};
use libfuzzer_sys::fuzz_target;

#[path = "scratch.rs"]
mod scratch;

fuzz_target!(|data: &[u8]| {
    let path = scratch::file(data, "yaml");
    match Config::load(&path) {
        Ok(cfg) => {
            for mode in [Mode::Gvins, Mode::Vins, Mode::Gins] {
                let _ = cfg.estimator_options(mode, false);
            }
            let _ = cfg.frontend_options();
            let _ = cfg.to_yaml("");
        }
        Err(e) => assert!(!e.to_string().contains('\n'), "a config error must be one line: {e}"),
    }
});
