//! Progress on stderr when it is a terminal; silent otherwise.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};
use pamip::pipeline::Stage;

pub struct Stages {
    bar: Option<ProgressBar>,
}

impl Stages {
    pub fn new(len: usize) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = ProgressBar::new(len as u64);
            b.set_style(
                ProgressStyle::with_template("{spinner} [{bar:30}] {pos}/{len} {msg} ({elapsed})")
                    .expect("valid template")
                    .progress_chars("=> "),
            );
            b.enable_steady_tick(std::time::Duration::from_millis(100));
            b
        });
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
