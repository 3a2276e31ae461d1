//! Finding the two font faces the layout measures with and the PDF embeds.

use std::path::Path;
use std::sync::{Arc, OnceLock};

use svg2pdf::usvg::{self, fontdb};

use super::{PdfError, Weight};

/// Where DejaVu Sans lives on Debian/Ubuntu, Fedora, Arch and Alpine.
const DEJAVU_DIRS: [&str; 4] = [
    "/usr/share/fonts/truetype/dejavu",
    "/usr/share/fonts/dejavu-sans-fonts",
    "/usr/share/fonts/TTF",
    "/usr/share/fonts/dejavu",
];
pub(super) const PREFERRED_FAMILY: &str = "DejaVu Sans";
/// Tried in order among the system fonts when DejaVu Sans is not in
/// [`DEJAVU_DIRS`]; it may still be installed elsewhere.
const FALLBACK_FAMILIES: [&str; 5] = [
    PREFERRED_FAMILY,
    "Liberation Sans",
    "Noto Sans",
    "FreeSans",
    "Arial",
];

#[derive(Debug, Clone)]
pub(super) struct FaceBytes {
    pub(super) data: Vec<u8>,
    pub(super) index: u32,
}

pub(super) struct FontSet {
    db: Arc<fontdb::Database>,
    pub(super) family: String,
    pub(super) regular: FaceBytes,
    pub(super) bold: FaceBytes,
}

pub(super) fn fonts() -> Result<&'static FontSet, PdfError> {
    static FONTS: OnceLock<Option<FontSet>> = OnceLock::new();
    FONTS
        .get_or_init(FontSet::load)
        .as_ref()
        .ok_or(PdfError::NoFont)
}

impl FontSet {
    fn load() -> Option<FontSet> {
        let mut db = fontdb::Database::new();
        // Only the two faces the layout uses: with nothing else loaded, usvg
        // cannot substitute a second face, which would break determinism.
        if let Some(dir) = DEJAVU_DIRS
            .iter()
            .map(Path::new)
            .find(|dir| dir.join("DejaVuSans.ttf").is_file())
        {
            for file in ["DejaVuSans.ttf", "DejaVuSans-Bold.ttf"] {
                // Held in memory: a face loaded from a file is mapped anew
                // for every text run svg2pdf converts, which dominated the
                // time of a report with many charts. A missing or broken
                // bold face only costs the bold weight.
                if let Ok(bytes) = std::fs::read(dir.join(file)) {
                    db.load_font_data(bytes);
                }
            }
        }
        let family = if query_face(&db, PREFERRED_FAMILY, Weight::Regular).is_some() {
            PREFERRED_FAMILY.to_string()
        } else {
            db.load_system_fonts();
            fallback_family(&db)?
        };
        // Chart SVGs ask for "DejaVu Sans, sans-serif"; the generic name must
        // resolve to the face we measure with.
        db.set_sans_serif_family(family.clone());
        let regular = face_bytes(&db, &family, Weight::Regular)?;
        let bold = face_bytes(&db, &family, Weight::Bold).unwrap_or_else(|| regular.clone());
        Some(FontSet {
            db: Arc::new(db),
            family,
            regular,
            bold,
        })
    }
}

fn query_face(db: &fontdb::Database, family: &str, weight: Weight) -> Option<fontdb::ID> {
    db.query(&fontdb::Query {
        families: &[fontdb::Family::Name(family)],
        weight: match weight {
            Weight::Regular => fontdb::Weight::NORMAL,
            Weight::Bold => fontdb::Weight::BOLD,
        },
        stretch: fontdb::Stretch::Normal,
        style: fontdb::Style::Normal,
    })
}

fn fallback_family(db: &fontdb::Database) -> Option<String> {
    let known = FALLBACK_FAMILIES
        .iter()
        .find(|family| query_face(db, family, Weight::Regular).is_some());
    match known {
        Some(family) => Some(family.to_string()),
        // Sorting makes the choice independent of directory listing order.
        None => db
            .faces()
            .filter_map(|face| face.families.first().map(|(name, _)| name.clone()))
            .min(),
    }
}

fn face_bytes(db: &fontdb::Database, family: &str, weight: Weight) -> Option<FaceBytes> {
    let id = query_face(db, family, weight)?;
    db.with_face_data(id, |data, index| FaceBytes {
        data: data.to_vec(),
        index,
    })
}

pub(super) fn usvg_options(fonts: &FontSet) -> usvg::Options<'static> {
    usvg::Options {
        fontdb: Arc::clone(&fonts.db),
        font_family: fonts.family.clone(),
        ..usvg::Options::default()
    }
}
