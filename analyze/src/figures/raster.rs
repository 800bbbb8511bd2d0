//! SVG → PNG through resvg, for `--format png`: the very SVG that `--format svg` writes, rasterised
//! at a given number of device pixels per SVG pixel on a white background, text set in the system's
//! sans-serif font (DejaVu Sans where installed, which the SVG layout's width estimates assume).

use std::sync::{Arc, OnceLock};

use resvg::tiny_skia::{Pixmap, Transform};
use resvg::usvg::{self, fontdb};

/// Largest device pixels per SVG pixel (a 720 × 540 plot at 8 is 5760 × 4320).
pub(crate) const MAX_SCALE: f32 = 8.0;

/// Sans-serif families tried in order for the SVG's `sans-serif`.
const SANS: [&str; 3] = ["DejaVu Sans", "Liberation Sans", "Arial"];

/// The system fonts, loaded once.
fn fonts() -> Arc<fontdb::Database> {
    static FONTS: OnceLock<Arc<fontdb::Database>> = OnceLock::new();
    FONTS
        .get_or_init(|| {
            let mut db = fontdb::Database::new();
            db.load_system_fonts();
            let has = |family: &str| db.faces().any(|f| f.families.iter().any(|(name, _)| name == family));
            if let Some(family) = SANS.into_iter().find(|f| has(f)) {
                db.set_sans_serif_family(family);
            }
            Arc::new(db)
        })
        .clone()
}

/// The PNG of an SVG document at `scale` device pixels per SVG pixel (0 < scale ≤ [`MAX_SCALE`]).
pub(crate) fn svg_to_png(svg: &str, scale: f32) -> Result<Vec<u8>, String> {
    if !(scale > 0.0 && scale <= MAX_SCALE) {
        return Err(format!("PNG scale {scale} is not in (0, {MAX_SCALE}]"));
    }
    let options = usvg::Options { fontdb: fonts(), ..usvg::Options::default() };
    let tree = usvg::Tree::from_str(svg, &options).map_err(|e| format!("SVG not readable for PNG: {e}"))?;
    let size = tree.size().to_int_size().scale_by(scale).ok_or("PNG size overflows")?;
    let mut pixmap = Pixmap::new(size.width(), size.height()).ok_or("PNG of zero size")?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    resvg::render(&tree, Transform::from_scale(scale, scale), &mut pixmap.as_mut());
    // The background is opaque, so premultiplied RGBA is plain RGB with alpha 255: write RGB.
    let rgb: Vec<u8> = pixmap.data().chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
    encode_rgb(&rgb, size.width(), size.height()).map_err(|e| format!("PNG encoding failed: {e}"))
}

/// An 8-bit RGB PNG at the best compression, adaptive filters.
fn encode_rgb(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Best);
    encoder.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    encoder.write_header()?.write_image_data(rgb)?;
    Ok(out)
}
