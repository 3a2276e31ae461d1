//! The committed HTML report in a real browser: headless Chromium loads
//! `reports/paper/report.html`, runs its script, and must show the sizing
//! table, every chart, the filters the script adds, no console message, and
//! a first screen that is not blank. `.ci/run` installs Chromium; where it
//! cannot be found the test says so and passes without checking.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// `$CHROMIUM`, else the first of the usual names on PATH.
fn chromium() -> Option<String> {
    let candidates = std::env::var("CHROMIUM")
        .into_iter()
        .chain(["chromium", "chromium-browser", "google-chrome"].map(String::from));
    candidates.into_iter().find(|name| {
        Command::new(name)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

struct Loaded {
    dom: String,
    /// Console messages the page produced.
    console: Vec<String>,
}

/// Headless Chromium run with `args` on `page`; it must succeed.
fn headless(browser: &str, args: &[String], page: &Path) -> Output {
    let out = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
        ])
        .args(args)
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("chromium runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The DOM after the page's scripts ran, and its console messages.
fn load(browser: &str, page: &Path) -> Loaded {
    let args = ["--enable-logging=stderr", "--v=0", "--dump-dom"].map(String::from);
    let out = headless(browser, &args, page);
    Loaded {
        dom: String::from_utf8_lossy(&out.stdout).into_owned(),
        console: String::from_utf8_lossy(&out.stderr)
            .lines()
            .filter(|l| l.contains(":CONSOLE"))
            .map(String::from)
            .collect(),
    }
}

/// Bytes of a PNG screenshot of the page's first 1280 × 900 screen.
fn screenshot_bytes(browser: &str, page: &Path, png: &Path) -> u64 {
    let args = [
        "--window-size=1280,900".to_string(),
        format!("--screenshot={}", png.display()),
    ];
    headless(browser, &args, page);
    let bytes = std::fs::read(png).expect("a screenshot");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    bytes.len() as u64
}

#[test]
fn the_paper_report_loads_in_a_browser_with_its_tables_charts_and_filters() {
    let Some(browser) = chromium() else {
        eprintln!(
            "skipped: no Chromium found (install Debian's `chromium`, or set CHROMIUM); .ci/run installs it"
        );
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    // The detector must see a broken page's error, or it proves nothing.
    let broken = dir.path().join("broken.html");
    std::fs::write(
        &broken,
        "<!DOCTYPE html><html><body><p>x</p><script>noSuchFunction();</script></body></html>",
    )
    .unwrap();
    let console = load(&browser, &broken).console;
    assert!(
        console.iter().any(|l| l.contains("noSuchFunction")),
        "{console:?}"
    );

    let page = repo("reports/paper/report.html");
    let source = std::fs::read_to_string(&page).unwrap();
    let loaded = load(&browser, &page);
    assert!(loaded.console.is_empty(), "{:?}", loaded.console);
    let dom = &loaded.dom;
    assert!(dom.contains("Summary: how many containers the presses serve"));
    assert!(dom.contains("containers<br>(controller to install)"));
    let count = |text: &str, tag: &str| text.matches(tag).count();
    assert!(count(&source, "<figure") >= 10);
    assert_eq!(count(dom, "<svg"), count(&source, "<svg"));
    assert_eq!(count(dom, "<table"), count(&source, "<table"));
    // The script ran: a filter row above the tables with layout or agent
    // columns, and every header sortable.
    assert!(
        count(dom, "<select") >= 5,
        "{} filters",
        count(dom, "<select")
    );
    assert_eq!(count(dom, "class=\"sortable\""), count(&source, "<th "));

    let blank = dir.path().join("blank.html");
    std::fs::write(&blank, "<!DOCTYPE html><html><body></body></html>").unwrap();
    let empty = screenshot_bytes(&browser, &blank, &dir.path().join("blank.png"));
    let first_screen = screenshot_bytes(&browser, &page, &dir.path().join("report.png"));
    assert!(
        first_screen > 5 * empty,
        "the first screen ({first_screen} bytes of PNG) looks as empty as a blank page ({empty})"
    );
}
