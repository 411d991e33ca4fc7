//! A `log` sink for usvg: usvg reports bad attributes and unsupported features only as log
//! warnings, so while a template loads they are captured (per thread) and handed back to the
//! caller, who shows them to the user. Outside a capture, warnings go to stderr.

use std::cell::RefCell;
use std::sync::Once;

thread_local! {
    static CAPTURE: RefCell<Option<Vec<String>>> = const { RefCell::new(None) };
}

struct Sink;

impl log::Log for Sink {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= log::Level::Warn
    }

    fn log(&self, r: &log::Record) {
        if !self.enabled(r.metadata()) {
            return;
        }
        let text = format!("{}", r.args());
        let captured = CAPTURE.with(|c| match c.borrow_mut().as_mut() {
            Some(v) => {
                v.push(text.clone());
                true
            }
            None => false,
        });
        if !captured {
            eprintln!("{}: {text}", r.level().as_str().to_lowercase());
        }
    }

    fn flush(&self) {}
}

static SINK: Sink = Sink;
static INSTALL: Once = Once::new();

/// Installs the sink as the process's logger unless another logger is already installed.
pub fn install() {
    INSTALL.call_once(|| {
        if log::set_logger(&SINK).is_ok() {
            log::set_max_level(log::LevelFilter::Warn);
        }
    });
}

/// Runs `f`, returning what it logged at warning level or above on this thread.
pub fn capture<R>(f: impl FnOnce() -> R) -> (R, Vec<String>) {
    install();
    let outer = CAPTURE.with(|c| c.borrow_mut().replace(Vec::new()));
    let r = f();
    let got = CAPTURE.with(|c| std::mem::replace(&mut *c.borrow_mut(), outer)).unwrap_or_default();
    (r, got)
}
