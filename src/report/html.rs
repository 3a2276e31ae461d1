//! `report.html`: the report as one self-contained page for a browser, from
//! the same elements as the Markdown and the PDF. Charts are inline SVG, the
//! style is inline CSS, and a contents list links every part and section.
//! A small inline script lets a reader sort a table by any column and
//! filter it by layout and agent; without the script the page reads the
//! same, unsorted. No file is fetched, from the network or beside it.
//!
//! Apart from its doctype the page is well-formed XML (the script sits in a
//! CDATA section), so tests can read it with an XML parser.

use std::collections::BTreeSet;
use std::fmt::Write;

use crate::render::xml_escape;
use crate::report::content::Element;
use crate::report::tables::Table;

/// Columns a table can be filtered by.
const FILTER_COLUMNS: [&str; 2] = ["layout", "agent"];

const STYLE: &str = r#"
body { font-family: "DejaVu Sans", system-ui, sans-serif; color: #212121; margin: 0; line-height: 1.45; }
main { max-width: 1100px; margin: 0 auto; padding: 1rem 1.5rem 4rem; }
nav.contents { background: #f4f5f7; border-bottom: 1px solid #dde; padding: 0.6rem 1.5rem; font-size: 0.9rem; }
nav.contents ul { margin: 0.2rem 0; padding-left: 1.2rem; }
nav.contents > ul { columns: 2; }
h1 { border-bottom: 2px solid #444; padding-bottom: 0.3rem; }
h2 { margin-top: 2.5rem; border-bottom: 1px solid #ccd; }
code { background: #f0f0f3; padding: 0 0.2em; border-radius: 3px; }
.table-wrap { overflow-x: auto; margin: 0.8rem 0 1.2rem; }
table.data { border-collapse: collapse; font-size: 0.82rem; }
table.data th, table.data td { border-bottom: 1px solid #e2e2e8; padding: 0.25rem 0.55rem; text-align: left; vertical-align: top; }
table.data thead th { background: #e8eaf0; position: sticky; top: 0; }
table.data th.sortable { cursor: pointer; }
table.data th[aria-sort="ascending"]::after { content: " \25B2"; }
table.data th[aria-sort="descending"]::after { content: " \25BC"; }
table.data tbody tr:nth-child(even) { background: #fafafc; }
.filters { font-size: 0.85rem; margin-top: 0.6rem; }
.filters label { margin-right: 1rem; }
figure { margin: 1rem 0 1.8rem; }
figure svg { max-width: 100%; height: auto; }
figcaption { font-size: 0.85rem; color: #555; }
p.note { color: #444; font-size: 0.9rem; }
"#;

const SCRIPT: &str = r#"
(function () {
  function number(text) {
    var match = text.trim().match(/^[-+]?[0-9]+(\.[0-9]+)?/);
    return match ? parseFloat(match[0]) : null;
  }
  function compare(a, b) {
    var x = number(a), y = number(b);
    if (x !== null && y !== null) { return x - y; }
    if (x !== null) { return -1; }
    if (y !== null) { return 1; }
    return a.localeCompare(b, undefined, { numeric: true });
  }
  function sortBy(table, column, header) {
    var body = table.tBodies[0];
    var rows = Array.prototype.slice.call(body.rows);
    var direction = header.getAttribute("aria-sort") === "ascending" ? -1 : 1;
    rows.sort(function (r, s) {
      return direction * compare(r.cells[column].textContent, s.cells[column].textContent);
    });
    Array.prototype.forEach.call(header.parentNode.cells, function (cell) { cell.removeAttribute("aria-sort"); });
    header.setAttribute("aria-sort", direction === 1 ? "ascending" : "descending");
    rows.forEach(function (row) { body.appendChild(row); });
  }
  function filter(table, selects) {
    Array.prototype.forEach.call(table.tBodies[0].rows, function (row) {
      var shown = selects.every(function (s) {
        return s.select.value === "" || row.cells[s.column].textContent.trim() === s.select.value;
      });
      row.hidden = !shown;
    });
  }
  document.querySelectorAll("table.data").forEach(function (table) {
    var headers = table.tHead.rows[0].cells;
    var selects = [];
    Array.prototype.forEach.call(headers, function (header, column) {
      header.classList.add("sortable");
      header.tabIndex = 0;
      header.title = "Sort by this column";
      header.addEventListener("click", function () { sortBy(table, column, header); });
      header.addEventListener("keydown", function (e) { if (e.key === "Enter") { sortBy(table, column, header); } });
      var name = header.textContent.trim();
      if (FILTERS.indexOf(name) < 0) { return; }
      var values = [];
      Array.prototype.forEach.call(table.tBodies[0].rows, function (row) {
        var value = row.cells[column].textContent.trim();
        if (values.indexOf(value) < 0) { values.push(value); }
      });
      if (values.length < 2) { return; }
      var select = document.createElement("select");
      select.add(new Option("all", ""));
      values.forEach(function (v) { select.add(new Option(v, v)); });
      select.addEventListener("change", function () { filter(table, selects); });
      selects.push({ column: column, select: select, name: name });
    });
    if (selects.length === 0) { return; }
    var bar = document.createElement("div");
    bar.className = "filters";
    selects.forEach(function (s) {
      var label = document.createElement("label");
      label.textContent = s.name + " ";
      label.appendChild(s.select);
      bar.appendChild(label);
    });
    table.parentNode.parentNode.insertBefore(bar, table.parentNode);
  });
})();
"#;

/// Renders the report elements as one HTML page.
pub(crate) fn render(elements: &[Element]) -> String {
    let title = elements
        .iter()
        .find_map(|e| match e {
            Element::Heading(1, text) => Some(text.as_str()),
            _ => None,
        })
        .unwrap_or("bunkerlab report");
    let mut ids = Ids::default();
    let mut contents = Contents::default();
    let mut body = String::new();
    for element in elements {
        match element {
            Element::Heading(level, text) => {
                let id = ids.next(text);
                if *level > 1 {
                    contents.push(*level, &id, text);
                }
                let _ = writeln!(body, "<h{level} id=\"{id}\">{}</h{level}>", inline(text));
            }
            Element::Paragraph(text) => {
                let _ = writeln!(body, "<p>{}</p>", inline(text));
            }
            Element::Note(text) => {
                let _ = writeln!(body, "<p class=\"note\">{}</p>", inline(text));
            }
            Element::Bullets(items) => {
                body.push_str("<ul>\n");
                for item in items {
                    let _ = writeln!(body, "<li>{}</li>", inline(item));
                }
                body.push_str("</ul>\n");
            }
            Element::Table(table) => table_html(&mut body, table),
            Element::Chart(chart) => {
                let _ = writeln!(
                    body,
                    "<figure id=\"{}\">\n{}\n<figcaption>{}</figcaption>\n</figure>",
                    ids.next(&chart.title),
                    chart.svg.trim(),
                    escape(&chart.title)
                );
            }
        }
    }
    let filters = FILTER_COLUMNS
        .iter()
        .map(|c| format!("\"{c}\""))
        .collect::<Vec<_>>()
        .join(", ");
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\"/>\n\
<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"/>\n\
<title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n\
<nav class=\"contents\" aria-label=\"Contents\">\n<strong>Contents</strong>\n{}</nav>\n\
<main>\n{body}</main>\n<script>//<![CDATA[\nvar FILTERS = [{filters}];{SCRIPT}//]]></script>\n</body>\n</html>\n",
        escape(title),
        contents.finish()
    )
}

fn table_html(out: &mut String, table: &Table) {
    let cell = |text: &str| escape_lines(text, "<br/>");
    out.push_str("<div class=\"table-wrap\">\n<table class=\"data\">\n<thead><tr>");
    for header in &table.header {
        let _ = write!(out, "<th scope=\"col\">{}</th>", cell(header));
    }
    out.push_str("</tr></thead>\n<tbody>\n");
    for row in &table.rows {
        out.push_str("<tr>");
        for value in row {
            let _ = write!(out, "<td>{}</td>", cell(value));
        }
        out.push_str("</tr>\n");
    }
    out.push_str("</tbody>\n</table>\n</div>\n");
}

/// The page's element ids: a slug of the text, made unique.
#[derive(Default)]
struct Ids(BTreeSet<String>);

impl Ids {
    fn next(&mut self, text: &str) -> String {
        let mut slug = String::new();
        for c in text.chars().flat_map(char::to_lowercase) {
            if c.is_ascii_alphanumeric() {
                slug.push(c);
            } else if !slug.is_empty() && !slug.ends_with('-') {
                slug.push('-');
            }
        }
        let base = match slug.trim_end_matches('-') {
            "" => "section".to_string(),
            s => s.to_string(),
        };
        let id = (1..)
            .map(|k| {
                if k == 1 {
                    base.clone()
                } else {
                    format!("{base}-{k}")
                }
            })
            .find(|id| !self.0.contains(id))
            .expect("some suffix is free");
        self.0.insert(id.clone());
        id
    }
}

/// The contents list: parts (level 2) with their sections (level 3).
#[derive(Default)]
struct Contents {
    html: String,
    open_sections: bool,
    any_part: bool,
}

impl Contents {
    fn push(&mut self, level: u8, id: &str, text: &str) {
        let link = format!("<a href=\"#{id}\">{}</a>", inline(text));
        if level == 2 || !self.any_part {
            self.close_sections();
            if self.any_part {
                self.html.push_str("</li>\n");
            }
            let _ = write!(self.html, "<li>{link}");
            self.any_part = true;
        } else {
            if !self.open_sections {
                self.html.push_str("\n<ul>\n");
                self.open_sections = true;
            }
            let _ = writeln!(self.html, "<li>{link}</li>");
        }
    }

    fn close_sections(&mut self) {
        if self.open_sections {
            self.html.push_str("</ul>\n");
            self.open_sections = false;
        }
    }

    fn finish(mut self) -> String {
        self.close_sections();
        if self.any_part {
            self.html.push_str("</li>\n");
        }
        format!("<ul>\n{}</ul>\n", self.html)
    }
}

/// Escaped text whose line breaks are `line_break`.
fn escape_lines(text: &str, line_break: &str) -> String {
    text.split('\n')
        .map(xml_escape)
        .collect::<Vec<_>>()
        .join(line_break)
}

/// Escaped running text (a line break stays a line break in the source).
fn escape(text: &str) -> String {
    escape_lines(text, "\n")
}

/// Escaped text with the report's `code` spans set as code.
fn inline(text: &str) -> String {
    let parts: Vec<&str> = text.split('`').collect();
    // An unpaired backtick stays a backtick.
    if parts.len().is_multiple_of(2) {
        return escape(text);
    }
    parts
        .iter()
        .enumerate()
        .map(|(k, part)| {
            if k % 2 == 1 {
                format!("<code>{}</code>", escape(part))
            } else {
                escape(part)
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::charts::Chart;

    /// The page as XML, without its doctype.
    fn parse(html: &str) -> roxmltree::Document<'_> {
        let xml = html.strip_prefix("<!DOCTYPE html>\n").expect("a doctype");
        roxmltree::Document::parse(xml).expect("the page is well-formed")
    }

    #[test]
    fn every_element_is_rendered_escaped_and_every_section_is_linked() {
        let chart = Chart {
            file_name: "c.svg".into(),
            title: "Sizing <all>".into(),
            svg: "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"10\" height=\"10\"><rect width=\"5\" height=\"5\"/></svg>".into(),
        };
        let table = Table {
            header: vec!["layout".into(), "agent".into(), "volume".into()],
            rows: vec![
                vec!["7b1p".into(), "greedy-high".into(), "903 [899, 907]".into()],
                vec![
                    "12b1p".into(),
                    "ppo-cl & co".into(),
                    "1300\n(2 seeds)".into(),
                ],
            ],
        };
        let elements = [
            Element::Heading(1, "Sweep report: paper".into()),
            Element::Heading(2, "Summary".into()),
            Element::Paragraph("θ* from `sweep.theta_star` < 1".into()),
            Element::Chart(&chart),
            Element::Heading(2, "Variant nominal".into()),
            Element::Heading(3, "Summary".into()),
            Element::Note("a note".into()),
            Element::Bullets(vec!["one".into(), "two".into()]),
            Element::Table(table),
        ];
        let html = render(&elements);
        let doc = parse(&html);
        let all = |tag: &'static str| doc.descendants().filter(move |n| n.has_tag_name(tag));
        assert_eq!(
            all("title").next().unwrap().text(),
            Some("Sweep report: paper")
        );
        assert_eq!(all("table").count(), 1);
        assert_eq!(all("tr").count(), 3);
        assert_eq!(all("svg").count(), 1);
        assert_eq!(
            all("li")
                .filter(|n| n.ancestors().all(|a| !a.has_tag_name("nav")))
                .count(),
            2
        );
        let code: Vec<_> = all("code").filter_map(|n| n.text()).collect();
        assert_eq!(code, ["sweep.theta_star"]);
        assert!(html.contains("ppo-cl &amp; co") && html.contains("1300<br/>(2 seeds)"));
        assert!(html.contains("Sizing &lt;all&gt;"));
        // Ids are unique, and every contents link points at one.
        let ids: Vec<&str> = doc
            .descendants()
            .filter_map(|n| n.attribute("id"))
            .collect();
        let unique: BTreeSet<&str> = ids.iter().copied().collect();
        assert_eq!(unique.len(), ids.len(), "{ids:?}");
        let links: Vec<&str> = all("a").filter_map(|a| a.attribute("href")).collect();
        assert_eq!(links, ["#summary", "#variant-nominal", "#summary-2"]);
        assert!(links.iter().all(|l| unique.contains(&l[1..])));
        // Nothing is fetched: no external reference of any kind.
        for attribute in ["src", "href"] {
            assert!(doc
                .descendants()
                .filter_map(|n| n.attribute(attribute))
                .all(|v| v.starts_with('#')));
        }
    }

    #[test]
    fn unpaired_backticks_stay_text() {
        assert_eq!(inline("a ` b"), "a ` b");
        assert_eq!(inline("`x` and `y`"), "<code>x</code> and <code>y</code>");
    }
}
