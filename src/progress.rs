//! Progress bars on stderr, styled alike for every long command: a group
//! with an overall bar (with its ETA) and a bar per item, or a lone bar.
//!
//! A leaf module: templates are `indicatif` templates, written by the caller.

use std::borrow::Cow;
use std::time::Duration;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

/// How often the overall bar redraws by itself, so that its rate and ETA
/// move on while no item reports progress.
const OVERALL_TICK: Duration = Duration::from_millis(500);

/// Bars drawn together: one overall bar and bars per item below it.
pub struct Bars {
    group: MultiProgress,
}

impl Bars {
    /// Bars on stderr, or drawn nowhere when not `visible`.
    pub fn new(visible: bool) -> Self {
        let group = MultiProgress::new();
        if !visible {
            group.set_draw_target(ProgressDrawTarget::hidden());
        }
        Self { group }
    }

    /// The overall bar: filled with `=>`, redrawn every half second.
    pub fn overall(
        &self,
        len: u64,
        template: &str,
        prefix: impl Into<Cow<'static, str>>,
    ) -> ProgressBar {
        let bar = self.group.add(
            ProgressBar::new(len)
                .with_style(style(template).progress_chars("=> "))
                .with_prefix(prefix),
        );
        bar.enable_steady_tick(OVERALL_TICK);
        bar
    }

    /// A bar of one item, in indicatif's default fill.
    pub fn item(
        &self,
        len: u64,
        template: &str,
        prefix: impl Into<Cow<'static, str>>,
    ) -> ProgressBar {
        self.group.add(
            ProgressBar::new(len)
                .with_style(style(template))
                .with_prefix(prefix),
        )
    }
}

/// A bar on its own, in the item bars' fill.
pub fn lone(len: u64, template: &str) -> ProgressBar {
    ProgressBar::new(len).with_style(style(template))
}

/// Templates are fixed text of the callers, so a bad one is a bug.
fn style(template: &str) -> ProgressStyle {
    ProgressStyle::with_template(template).expect("a valid progress template")
}
