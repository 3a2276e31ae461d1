//! The PDF file: page layers and charts converted by svg2pdf and placed as
//! Form XObjects on pdf-writer pages.

use std::collections::HashMap;

use pdf_writer::{Content, Name, Pdf, Rect, Ref, TextStr};
use svg2pdf::usvg;

use super::flow::PageDraft;
use super::{PdfError, PAGE_HEIGHT, PAGE_WIDTH};

/// An SVG converted to a self-contained PDF chunk whose root is a Form
/// XObject of 1×1 pt, to be scaled to its placement.
pub(super) struct ConvertedSvg {
    chunk: pdf_writer::Chunk,
    root: Ref,
    pub(super) width: f64,
    pub(super) height: f64,
}

impl ConvertedSvg {
    pub(super) fn new(tree: &usvg::Tree, what: &str) -> Result<Self, PdfError> {
        let (chunk, root) = svg2pdf::to_chunk(tree, svg2pdf::ConversionOptions::default())
            .map_err(|e| PdfError::Conversion {
                what: what.to_string(),
                reason: e.to_string(),
            })?;
        let size = tree.size();
        Ok(ConvertedSvg {
            chunk,
            root,
            width: f64::from(size.width()),
            height: f64::from(size.height()),
        })
    }

    fn from_page_layer(
        elements: &str,
        options: &usvg::Options,
        what: &str,
    ) -> Result<Self, PdfError> {
        let svg = format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{PAGE_WIDTH}" height="{PAGE_HEIGHT}" viewBox="0 0 {PAGE_WIDTH} {PAGE_HEIGHT}">{elements}</svg>"#
        );
        let tree = usvg::Tree::from_str(&svg, options).map_err(|e| PdfError::Conversion {
            what: what.to_string(),
            reason: e.to_string(),
        })?;
        ConvertedSvg::new(&tree, what)
    }
}

/// Writes `chunk` into `pdf` with fresh object numbers; returns its root.
fn embed(pdf: &mut Pdf, next_ref: &mut Ref, converted: &ConvertedSvg) -> Ref {
    let mut renumbered = HashMap::new();
    let chunk = converted
        .chunk
        .renumber(|old| *renumbered.entry(old).or_insert_with(|| next_ref.bump()));
    pdf.extend(&chunk);
    renumbered[&converted.root]
}

pub(super) fn assemble(
    pages: &[PageDraft],
    charts: &[ConvertedSvg],
    options: &usvg::Options,
    title: Option<&str>,
) -> Result<Vec<u8>, PdfError> {
    let mut next_ref = Ref::new(1);
    let catalog = next_ref.bump();
    let page_tree = next_ref.bump();
    let info = next_ref.bump();
    let page_refs: Vec<Ref> = pages.iter().map(|_| next_ref.bump()).collect();

    let mut pdf = Pdf::new();
    pdf.catalog(catalog).pages(page_tree);
    pdf.pages(page_tree)
        .kids(page_refs.iter().copied())
        .count(page_refs.len() as i32);
    let mut document_info = pdf.document_info(info);
    if let Some(title) = title {
        document_info.title(TextStr(title));
    }
    document_info.producer(TextStr("bunkerlab"));
    drop(document_info);

    for (number, (page, &page_ref)) in pages.iter().zip(&page_refs).enumerate() {
        let what = format!("page {}", number + 1);
        let mut xobjects: Vec<(String, Ref)> = Vec::new();
        let mut content = Content::new();
        let full_page = [PAGE_WIDTH as f32, 0.0, 0.0, PAGE_HEIGHT as f32, 0.0, 0.0];

        let regular = ConvertedSvg::from_page_layer(&page.regular_layer, options, &what)?;
        xobjects.push(("Regular".into(), embed(&mut pdf, &mut next_ref, &regular)));
        place(&mut content, full_page, "Regular");
        if !page.bold_layer.is_empty() {
            let bold = ConvertedSvg::from_page_layer(&page.bold_layer, options, &what)?;
            xobjects.push(("Bold".into(), embed(&mut pdf, &mut next_ref, &bold)));
            place(&mut content, full_page, "Bold");
        }
        for placement in &page.charts {
            let name = format!("Chart{}", placement.chart);
            xobjects.push((
                name.clone(),
                embed(&mut pdf, &mut next_ref, &charts[placement.chart]),
            ));
            let pdf_bottom = PAGE_HEIGHT - placement.y - placement.height;
            let transform = [
                placement.width as f32,
                0.0,
                0.0,
                placement.height as f32,
                placement.x as f32,
                pdf_bottom as f32,
            ];
            place(&mut content, transform, &name);
        }

        let content_ref = next_ref.bump();
        pdf.stream(content_ref, &content.finish());
        let mut page_writer = pdf.page(page_ref);
        page_writer
            .media_box(Rect::new(0.0, 0.0, PAGE_WIDTH as f32, PAGE_HEIGHT as f32))
            .parent(page_tree)
            .contents(content_ref);
        let mut resources = page_writer.resources();
        let mut dictionary = resources.x_objects();
        for (name, reference) in &xobjects {
            dictionary.pair(Name(name.as_bytes()), *reference);
        }
    }
    Ok(pdf.finish())
}

fn place(content: &mut Content, transform: [f32; 6], xobject: &str) {
    content
        .save_state()
        .transform(transform)
        .x_object(Name(xobject.as_bytes()))
        .restore_state();
}
