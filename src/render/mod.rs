//! Pictures of a plan: the terrain, the path, its profile, its curvature and
//! the optimizer's convergence (the paper's Figures 2 and 6-9), drawn with
//! plotters into PNG or SVG.
//!
//! [`load`] reads what there is to draw (a plan.json, a mission file for
//! the terrain alone, or a `dhole compare` folder) into one [`Scene`]
//! (`scene`); [`render_to_file`] picks the back-end from the output name
//! and writes the file whole or not at all (`output`); colours, fonts and
//! sizes are in `style`. Each view lives in its own file and draws onto any
//! plotters drawing area, so PNG and SVG come from the same code.
//!
//! Text is drawn with DejaVu Sans compiled into the binary
//! (assets/fonts/), so a machine without any system font renders labels.

mod convergence;
mod curvature;
mod output;
mod overview;
mod profile;
mod scene;
mod style;
mod terrain3d;
mod top;

pub use output::{render, render_to_file, Format};
pub use scene::{load, Run, Scene, Source, Waypoint};

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::PathBuf;
use style::Ink;

/// A picture that could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// An input file could not be read.
    #[error("{file}: cannot read: {source}")]
    Read {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// An input file is not what it should be.
    #[error("{file}: {reason}")]
    Input {
        /// The file or folder.
        file: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// The view needs something the input does not have.
    #[error("{file}: view `{view}` {reason}")]
    View {
        /// The input.
        file: PathBuf,
        /// The view asked for.
        view: &'static str,
        /// What it lacks.
        reason: &'static str,
    },
    /// The output name does not end in .png or .svg.
    #[error("{file}: output must end in .png or .svg")]
    Format {
        /// The output file.
        file: PathBuf,
    },
    /// The requested size cannot be drawn.
    #[error("size {width}x{height}: width and height must be 200..=10000 pixels")]
    Size {
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
    },
    /// plotters or the PNG encoder failed.
    #[error("{file}: cannot draw: {reason}")]
    Draw {
        /// The output file.
        file: PathBuf,
        /// The back-end's message.
        reason: String,
    },
    /// The output could not be written (the message names the file).
    #[error(transparent)]
    Write(#[from] std::io::Error),
}

/// What to draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum View {
    /// 3d, top, profile and convergence on one sheet with a title.
    Overview,
    /// Oblique shaded terrain with cylinders, path and waypoints.
    #[value(name = "3d")]
    ThreeD,
    /// Height-coloured map seen from above.
    Top,
    /// Altitude along the path over the terrain under it.
    #[value(alias = "side")]
    Profile,
    /// Curvature along the path.
    Curvature,
    /// Best fitness against evaluations.
    Convergence,
}

impl View {
    /// The name the command line uses.
    pub fn name(self) -> &'static str {
        match self {
            View::Overview => "overview",
            View::ThreeD => "3d",
            View::Top => "top",
            View::Profile => "profile",
            View::Curvature => "curvature",
            View::Convergence => "convergence",
        }
    }

    /// Default picture size, pixels.
    pub fn default_size(self) -> (u32, u32) {
        match self {
            View::Overview => (1600, 1200),
            _ => (1200, 900),
        }
    }
}

/// A drawing failure from any back-end, as text.
#[derive(Debug)]
pub(crate) struct DrawError(pub String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for DrawError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        DrawError(e.to_string())
    }
}

pub(crate) type Drawn = Result<(), DrawError>;

/// `f(0), ..., f(n - 1)`, in order, computed on the cores there are: a
/// picture reads the terrain at tens of thousands of points, and over a
/// DEM each read is the exact ground, not the planner's grid.
pub(crate) fn par_map<T: Send>(n: usize, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    use rayon::prelude::*;
    /// Fewest points a thread takes: below this, spreading the work costs
    /// more than it saves.
    const MIN_PER_THREAD: usize = 256;
    (0..n)
        .into_par_iter()
        .with_min_len(MIN_PER_THREAD)
        .map(f)
        .collect()
}

/// Draw one view onto an area; `raster` is true for the bitmap back-end
/// (finer surface meshes cost nothing there but bloat an SVG).
pub(crate) fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    scene: &Scene,
    view: View,
    raster: bool,
) -> Drawn {
    root.fill(&WHITE)?;
    let grid = match view {
        View::Overview if scene.runs.is_empty() => (2, 1),
        View::Overview => (2, 2),
        _ => (1, 1),
    };
    let k = Ink::new(root.dim_in_pixel(), grid, raster);
    match view {
        View::Overview => overview::draw(root, scene, &k),
        View::ThreeD => terrain3d::draw(root, scene, &k),
        View::Top => top::draw(root, scene, &k),
        View::Profile => profile::draw(root, scene, &k),
        View::Curvature => curvature::draw(root, scene, &k),
        View::Convergence => convergence::draw(root, scene, &k),
    }
}
