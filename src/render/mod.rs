//! Rendering with no knowledge of the simulator: SVG [`chart`]s drawn with
//! plotters, the paginated [`pdf`] built from text, tables and SVGs, and
//! [`markdown`] tables. Nothing here imports from the rest of the crate, so
//! every layer can draw.

pub mod chart;
pub mod markdown;
pub mod pdf;

/// Escapes markup characters and drops control characters, which XML
/// forbids: text for the SVG and XHTML this crate writes.
pub fn xml_escape(text: &str) -> String {
    let mut escaped = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => escaped.push_str("&amp;"),
            '<' => escaped.push_str("&lt;"),
            '>' => escaped.push_str("&gt;"),
            '"' => escaped.push_str("&quot;"),
            '\'' => escaped.push_str("&apos;"),
            c if c.is_control() => {}
            c => escaped.push(c),
        }
    }
    escaped
}
