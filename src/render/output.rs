//! Writing a picture: the back-end chosen from the output name (PNG or
//! SVG), the size checked, the view drawn into memory and then written to
//! the file whole through a temporary file, or not at all.
//!
//! Sizes are pixels, 200..=10000 on each side. PNG is 8-bit RGB; SVG keeps
//! its labels as `<text>`.

use super::scene::Scene;
use super::style::register_font;
use super::{draw, RenderError, View};
use crate::util::atomic_write::write_atomic;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// The back-end an output name asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// PNG through plotters' bitmap back-end.
    Png,
    /// SVG with `<text>` labels.
    Svg,
}

impl Format {
    /// From the output file's extension.
    pub fn of(file: &Path) -> Result<Format, RenderError> {
        match file
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("png") => Ok(Format::Png),
            Some("svg") => Ok(Format::Svg),
            _ => Err(RenderError::Format {
                file: file.to_path_buf(),
            }),
        }
    }
}

/// Render `view` of `scene` at `size` and write it to `out` (PNG or SVG by
/// its extension) through a temporary file.
pub fn render_to_file(
    scene: &Scene,
    view: View,
    out: &Path,
    size: (u32, u32),
) -> Result<(), RenderError> {
    let format = Format::of(out)?;
    let bytes = render(scene, view, format, size).map_err(|e| match e {
        RenderError::Draw { reason, .. } => RenderError::Draw {
            file: out.to_path_buf(),
            reason,
        },
        other => other,
    })?;
    write_atomic(out, &bytes)?;
    Ok(())
}

/// Render into memory: PNG bytes or SVG text.
pub fn render(
    scene: &Scene,
    view: View,
    format: Format,
    (w, h): (u32, u32),
) -> Result<Vec<u8>, RenderError> {
    if !(200..=10000).contains(&w) || !(200..=10000).contains(&h) {
        return Err(RenderError::Size {
            width: w,
            height: h,
        });
    }
    check_view(scene, view)?;
    register_font();
    let draw_err = |reason: String| RenderError::Draw {
        file: PathBuf::new(),
        reason,
    };
    match format {
        Format::Png => {
            let mut rgb = vec![0u8; w as usize * h as usize * 3];
            {
                let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
                draw(&root, scene, view, true).map_err(|e| draw_err(e.0))?;
                root.present().map_err(|e| draw_err(e.to_string()))?;
            }
            encode_png(&rgb, (w, h)).map_err(|e| draw_err(e.to_string()))
        }
        Format::Svg => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
                draw(&root, scene, view, false).map_err(|e| draw_err(e.0))?;
                root.present().map_err(|e| draw_err(e.to_string()))?;
            }
            Ok(svg.into_bytes())
        }
    }
}

fn check_view(scene: &Scene, view: View) -> Result<(), RenderError> {
    let needs_path = matches!(view, View::Profile | View::Curvature | View::Convergence);
    if needs_path && scene.runs.is_empty() {
        return Err(RenderError::View {
            file: scene.input.clone(),
            view: view.name(),
            reason: "needs a planned path; a mission file has only the terrain",
        });
    }
    Ok(())
}

fn encode_png(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        // Fast compression: rendering must not slow `dhole plan` down.
        enc.set_compression(png::Compression::Fast);
        let mut writer = enc.write_header()?;
        writer.write_image_data(rgb)?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::scene::tests::plan_over_a_peak;

    #[test]
    fn a_plan_without_a_trace_still_renders_every_view() {
        let mut plan = plan_over_a_peak();
        plan.convergence.clear();
        let scene = Scene::of_plan(Path::new("t.json"), plan);
        for view in [
            View::Overview,
            View::Convergence,
            View::ThreeD,
            View::Curvature,
        ] {
            let svg = render(&scene, view, Format::Svg, (800, 600)).unwrap();
            let svg = String::from_utf8(svg).unwrap();
            if matches!(view, View::Overview | View::Convergence) {
                assert!(svg.contains("no fitness trace recorded"), "{view:?}");
            }
        }
    }

    #[test]
    fn sizes_outside_200_to_10000_are_refused() {
        let scene = Scene::of_plan(Path::new("t.json"), plan_over_a_peak());
        for size in [(100, 600), (800, 20000)] {
            assert!(matches!(
                render(&scene, View::Top, Format::Png, size),
                Err(RenderError::Size { .. })
            ));
        }
        let png = render(&scene, View::Top, Format::Png, (200, 200)).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }

    #[test]
    fn format_follows_extension() {
        assert_eq!(Format::of(Path::new("a/b.PNG")).unwrap(), Format::Png);
        assert_eq!(Format::of(Path::new("b.svg")).unwrap(), Format::Svg);
        assert!(matches!(
            Format::of(Path::new("b.jpg")),
            Err(RenderError::Format { .. })
        ));
    }
}
