use super::fonts::PREFERRED_FAMILY;
use super::table::{fit_columns, TableLayout, MIN_TABLE_FONT_SIZE, TABLE_FONT_SIZE};
use super::*;
use crate::render::chart::{lines, LineSeries};

fn table(rows: usize, columns: usize) -> Block {
    Block::Table {
        header: (0..columns).map(|c| format!("col {c}")).collect(),
        rows: (0..rows)
            .map(|r| {
                (0..columns)
                    .map(|c| format!("{}", r * columns + c))
                    .collect()
            })
            .collect(),
    }
}

fn chart() -> Block {
    let series = vec![LineSeries {
        name: "agent".into(),
        points: vec![(0.0, 1.0), (1.0, 2.0)],
        err: None,
    }];
    Block::Svg(lines("CV% against θ", "θ [-]", "CV [%]", &series, &[]).unwrap())
}

fn measure() -> Measure<'static> {
    Measure::new(fonts().expect("a font is installed")).unwrap()
}

#[test]
fn output_is_a_pdf_with_embedded_fonts() {
    let pdf = render_pdf(&[
        Block::Title("Report".into()),
        Block::Paragraph("θ ± 5 % ≤ 1".into()),
    ])
    .unwrap();
    assert!(pdf.starts_with(b"%PDF-"));
    assert!(pdf.ends_with(b"%%EOF\n") || pdf.ends_with(b"%%EOF"));
    let text = String::from_utf8_lossy(&pdf);
    assert!(
        text.contains("/Subtype /Type0"),
        "fonts are embedded as real text"
    );
    if fonts().unwrap().family == PREFERRED_FAMILY {
        assert!(text
            .lines()
            .any(|line| line.trim_end().ends_with("+DejaVuSans")));
        assert!(text.contains("+DejaVuSans-Bold"));
    }
}

#[test]
fn title_and_small_table_fit_on_one_page() {
    let pdf = render_pdf(&[Block::Title("Sweep".into()), table(5, 4)]).unwrap();
    assert_eq!(page_count(&pdf), 1);
}

#[test]
fn page_break_and_chart_make_a_second_page() {
    let blocks = [
        Block::Title("Sweep".into()),
        table(5, 4),
        Block::PageBreak,
        chart(),
    ];
    assert_eq!(page_count(&render_pdf(&blocks).unwrap()), 2);
}

#[test]
fn repeated_and_leading_page_breaks_add_no_blank_pages() {
    let blocks = [
        Block::PageBreak,
        Block::Paragraph("a".into()),
        Block::PageBreak,
        Block::PageBreak,
        Block::Paragraph("b".into()),
        Block::PageBreak,
    ];
    assert_eq!(page_count(&render_pdf(&blocks).unwrap()), 2);
}

#[test]
fn empty_document_has_one_page() {
    assert_eq!(page_count(&render_pdf(&[]).unwrap()), 1);
}

#[test]
fn long_table_spills_over_pages_with_repeated_header() {
    // One-line rows at 9 pt: 9·4/3 line + 2·3 padding = 18 pt; the header
    // is the same. The body is 841.89 − 2·56.69 = 728.51 pt, so a page
    // holds ⌊(728.51 − 18) / 18⌋ = 39 rows and 200 rows need ⌈200/39⌉ = 6.
    let layout = TableLayout::new(
        &measure(),
        &["a".into(), "b".into()],
        &[vec!["1".into(), "2".into()]],
    );
    assert_eq!(layout.rows[0].height, 18.0);
    assert_eq!(
        ((BODY_HEIGHT - layout.header_height()) / 18.0).floor(),
        39.0
    );
    let pdf = render_pdf(&[table(200, 5)]).unwrap();
    assert_eq!(page_count(&pdf), 6);
}

#[test]
fn chart_that_does_not_fit_moves_to_next_page() {
    // 30 rows + header = 558 pt; the 800×480 chart scaled to the text
    // width is 289 pt tall, more than the 170 pt left.
    assert_eq!(
        page_count(&render_pdf(&[table(30, 3), chart()]).unwrap()),
        2
    );
    assert_eq!(
        page_count(&render_pdf(&[table(10, 3), chart()]).unwrap()),
        1
    );
}

#[test]
fn heading_moves_to_the_page_of_the_chart_it_introduces() {
    let blocks = [table(30, 3), Block::Heading("Results".into()), chart()];
    let fonts = fonts().unwrap();
    let options = usvg_options(fonts);
    let Block::Svg(svg) = &blocks[2] else {
        unreachable!()
    };
    let tree = usvg::Tree::from_str(svg, &options).unwrap();
    let charts = [ConvertedSvg::new(&tree, "chart").unwrap()];
    let mut flow = Flow::new(&fonts.family);
    flow.layout(&PreparedBlock::prepare(&measure(), &blocks, &charts));
    let pages = flow.finish_with_page_numbers();
    assert_eq!(pages.len(), 2);
    assert!(!pages[0].bold_layer.contains("Results"));
    assert!(pages[1].bold_layer.contains("Results"));
    assert_eq!(pages[1].charts.len(), 1);
}

#[test]
fn tall_svg_is_scaled_to_fit_one_page() {
    let tall = r#"<svg xmlns="http://www.w3.org/2000/svg" width="100" height="1000"><rect width="100" height="1000" fill="red"/></svg>"#;
    let pdf = render_pdf(&[Block::Svg(tall.into())]).unwrap();
    assert_eq!(page_count(&pdf), 1);
}

#[test]
fn wide_table_shrinks_font_to_fit_width() {
    let header: Vec<String> = (0..12)
        .map(|c| format!("a fairly long column title {c}"))
        .collect();
    let rows = vec![header.clone(); 3];
    let layout = TableLayout::new(&measure(), &header, &rows);
    assert!(layout.font_size < TABLE_FONT_SIZE);
    assert!(layout.font_size >= MIN_TABLE_FONT_SIZE);
    assert!(
        layout.width() <= TEXT_WIDTH + 1e-9,
        "width {}",
        layout.width()
    );
    assert!(
        layout.rows[0].cells[0].len() > 1,
        "cells wrap once the font is at its minimum"
    );
}

#[test]
fn narrow_table_keeps_natural_widths_and_right_aligns_numbers() {
    let layout = TableLayout::new(
        &measure(),
        &["layout".into(), "CV %".into()],
        &[
            vec!["7b1p".into(), "12.5 ± 0.3".into()],
            vec!["8b1p".into(), "".into()],
        ],
    );
    assert_eq!(layout.font_size, TABLE_FONT_SIZE);
    assert!(layout.width() < TEXT_WIDTH / 2.0);
    assert_eq!(layout.right_aligned, [false, true]);
}

#[test]
fn fit_columns_keeps_narrow_columns() {
    assert_eq!(
        fit_columns(vec![10.0, 100.0, 100.0], 110.0),
        [10.0, 50.0, 50.0]
    );
    assert_eq!(fit_columns(vec![10.0, 20.0], 100.0), [10.0, 20.0]);
}

#[test]
fn wrap_breaks_words_and_long_tokens() {
    let m = measure();
    let lines = m.wrap(
        "alpha beta gamma",
        m.width("alpha beta", 10.0, Weight::Regular),
        10.0,
        Weight::Regular,
    );
    assert_eq!(lines, ["alpha beta", "gamma"]);
    let pieces = m.wrap(
        "abcdefghij",
        m.width("abc", 10.0, Weight::Regular),
        10.0,
        Weight::Regular,
    );
    assert_eq!(pieces, ["abc", "def", "ghi", "j"]);
    assert_eq!(m.wrap("", 50.0, 10.0, Weight::Regular), [""]);
}

#[test]
fn overly_tall_row_is_truncated_to_fit_a_page() {
    let long_cell = "word ".repeat(5000);
    let pdf = render_pdf(&[Block::Table {
        header: vec!["h".into()],
        rows: vec![vec![long_cell]],
    }])
    .unwrap();
    assert_eq!(page_count(&pdf), 1);
}

#[test]
fn pdf_is_deterministic() {
    let blocks = [
        Block::Title("Sweep θ".into()),
        Block::Heading("Results".into()),
        Block::Paragraph("CV ≤ 5 % ± 1".into()),
        table(60, 4),
        chart(),
    ];
    let first = render_pdf(&blocks).unwrap();
    for _ in 0..3 {
        assert!(
            render_pdf(&blocks).unwrap() == first,
            "PDF bytes differ between runs"
        );
    }
}

#[test]
fn invalid_svg_is_an_error() {
    let error =
        render_pdf(&[Block::Paragraph("x".into()), Block::Svg("<not svg".into())]).unwrap_err();
    assert!(error.to_string().contains("block 1"), "{error}");
}

#[test]
fn degenerate_blocks_do_not_panic() {
    let blocks = [
        Block::Table {
            header: vec![],
            rows: vec![],
        },
        Block::Table {
            header: vec![],
            rows: vec![vec!["only body".into()], vec![]],
        },
        Block::Table {
            header: (0..80).map(|c| c.to_string()).collect(),
            rows: vec![],
        },
        Block::Paragraph(String::new()),
        Block::Paragraph("control\u{0}chars & <markup>".into()),
        Block::Heading("x".repeat(2000)),
    ];
    assert!(page_count(&render_pdf(&blocks).unwrap()) >= 1);
}

#[test]
fn page_count_ignores_page_tree() {
    assert_eq!(
        page_count(b"<< /Type /Pages >> << /Type /Page >> << /Type /Page/X >>"),
        2
    );
}
