//! Progress on stderr when it is a terminal; silent otherwise.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};
use pamip::eval::Progress;
use pamip::pipeline::Stage;

/// The bar's look: a spinner, the bar, `pos/len`, the message and the time so far.
pub const TEMPLATE: &str = "{spinner} [{bar:30}] {pos}/{len} {msg} ({elapsed})";

/// A bar of `len` steps drawn as `template` on stderr, when stderr is a terminal.
pub fn bar(len: u64, template: &str) -> Option<ProgressBar> {
    std::io::stderr().is_terminal().then(|| {
        let b = ProgressBar::new(len);
        b.set_style(
            ProgressStyle::with_template(template)
                .expect("valid template")
                .progress_chars("=> "),
        );
        b.enable_steady_tick(std::time::Duration::from_millis(100));
        b
    })
}

/// One step of an evaluation on `b`: the chain being built, the number of renders, one render
/// done.
pub fn eval_step(b: &ProgressBar, p: Progress) {
    match p {
        Progress::Chain(m) => b.set_message(format!("building {m}")),
        Progress::Renders(n) => {
            b.set_length(n as u64);
            b.set_position(0);
        }
        Progress::Render(s) => {
            b.inc(1);
            b.set_message(s);
        }
    }
}

pub struct Stages {
    bar: Option<ProgressBar>,
}

impl Stages {
    pub fn new(len: usize) -> Self {
        let bar = bar(len as u64, TEMPLATE);
        Stages { bar }
    }

    pub fn stage(&mut self, s: Stage) {
        if let Some(b) = &self.bar {
            if s != Stage::Load {
                b.inc(1);
            }
            b.set_message(match s {
                Stage::Load => "loading".to_string(),
                Stage::Measure => "measuring the surface".to_string(),
                Stage::Method(m) => format!("{m}"),
                Stage::Write => "writing".to_string(),
            });
        }
    }

    pub fn finish(self) {
        if let Some(b) = self.bar {
            b.finish_and_clear();
        }
    }
}
