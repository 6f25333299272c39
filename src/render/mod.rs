//! Pictures of a plan: the terrain, the path, its profile, its curvature and
//! the optimizer's convergence (the paper's Figures 2 and 6-9), drawn with
//! plotters into PNG or SVG.
//!
//! This file loads what there is to draw (a plan.json, a mission file for
//! the terrain alone, or a `dhole compare` folder) into one [`Scene`],
//! picks the back-end from the output name, and writes the file whole or
//! not at all. Each view lives in its own file and draws onto any plotters
//! drawing area, so PNG and SVG come from the same code.
//!
//! Text is drawn with DejaVu Sans compiled into the binary
//! (assets/fonts/), so a machine without any system font renders labels.

mod convergence;
mod curvature;
mod overview;
mod profile;
mod terrain3d;
mod top;

use crate::config;
use crate::plan::{PlanFile, Site};
use crate::terrain::{Ground, Surface};
use crate::util::atomic_write::write_atomic;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The font every label is drawn with, registered as plotters' "sans-serif".
const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The family name labels ask for; SVG viewers fall back to their own
/// sans-serif, the bitmap back-end uses [`FONT`].
pub(crate) const FAMILY: &str = "sans-serif";

/// A picture that could not be made.
#[derive(Debug, thiserror::Error)]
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

/// One mission waypoint as the exporter records it in plan.json.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint {
    /// Mission item sequence number.
    pub index: u32,
    /// Local [x east, y north, z up], metres.
    pub local: [f64; 3],
}

/// One planned path and what belongs to it.
#[derive(Debug, Clone)]
pub struct Run {
    /// Legend text: the algorithm.
    pub label: String,
    /// The plan it came from.
    pub plan: PlanFile,
    /// Mission waypoints, empty when plan.json has none.
    pub waypoints: Vec<Waypoint>,
}

/// A best-fitness curve.
#[derive(Debug, Clone)]
pub struct Curve {
    /// Legend text: the algorithm.
    pub label: String,
    /// Fitness evaluations at each point.
    pub evals: Vec<f64>,
    /// Best fitness (mean over runs for a compare folder).
    pub best: Vec<f64>,
    /// Standard deviation over runs, when there were several.
    pub std: Option<Vec<f64>>,
    /// Least and greatest best over runs, when there were several.
    pub range: Option<(Vec<f64>, Vec<f64>)>,
}

/// Where a scene came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// One plan.json.
    Plan,
    /// A mission file: terrain, start and goal only.
    Mission,
    /// A `dhole compare` folder.
    Compare,
}

/// Everything the views draw.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The input path, for messages.
    pub input: PathBuf,
    /// What kind of input it was.
    pub source: Source,
    /// Mission name.
    pub mission: String,
    /// Terrain seed (of the first run for a compare folder).
    pub terrain_seed: u64,
    /// The ground (of the first run for a compare folder).
    pub terrain: Ground,
    /// Start [x, y, z], metres.
    pub start: [f64; 3],
    /// Goal [x, y, z], metres.
    pub goal: [f64; 3],
    /// Safety height above terrain and obstacle tops, metres.
    pub h_safe: f64,
    /// The paths, one per algorithm; empty for a mission file.
    pub runs: Vec<Run>,
    /// Convergence curves, one per algorithm.
    pub curves: Vec<Curve>,
    /// Set when a compare folder's best runs flew over different terrains.
    pub terrain_note: Option<String>,
}

/// Load INPUT: a plan.json, a mission .toml, or a compare folder.
pub fn load(input: &Path) -> Result<Scene, RenderError> {
    if input.is_dir() {
        return load_compare(input);
    }
    let is_toml = input
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("toml"));
    if is_toml {
        load_mission(input)
    } else {
        let run = load_plan(input)?;
        let curve = plan_curve(&run.plan, &run.label);
        Ok(scene_of_runs(input, Source::Plan, vec![run], vec![curve]))
    }
}

impl Scene {
    /// Default picture size for a view of this scene, pixels: a mission
    /// file's overview has one row of panels, so it is half as tall.
    pub fn default_size(&self, view: View) -> (u32, u32) {
        match (view, self.source) {
            (View::Overview, Source::Mission) => (1600, 680),
            _ => view.default_size(),
        }
    }

    /// The scene of a plan already in memory (`dhole plan` draws what it
    /// has just written without reading it back); `file` names it in messages.
    pub fn of_plan(file: &Path, plan: PlanFile) -> Scene {
        let run = run_of(plan);
        let curve = plan_curve(&run.plan, &run.label);
        scene_of_runs(file, Source::Plan, vec![run], vec![curve])
    }

    /// A compare folder's scene from best plans in memory, each with its
    /// convergence curve (same order, same labels).
    pub fn of_compare(
        dir: &Path,
        runs: Vec<Run>,
        curves: Vec<Curve>,
    ) -> Result<Scene, RenderError> {
        if runs.is_empty() {
            return Err(RenderError::Input {
                file: dir.to_path_buf(),
                reason: "no best runs to draw".into(),
            });
        }
        Ok(scene_of_runs(dir, Source::Compare, runs, curves))
    }
}

fn load_mission(input: &Path) -> Result<Scene, RenderError> {
    let cfg = config::load(input).map_err(|e| RenderError::Input {
        file: input.to_path_buf(),
        reason: strip_prefix(&e.to_string(), input),
    })?;
    let world = Site::new(&cfg).map_err(|e| RenderError::Input {
        file: input.to_path_buf(),
        reason: e.to_string(),
    })?;
    Ok(Scene {
        input: input.to_path_buf(),
        source: Source::Mission,
        mission: cfg.name.clone(),
        terrain_seed: cfg.terrain.seed,
        terrain: world.ground,
        start: cfg.start,
        goal: cfg.goal,
        h_safe: cfg.planner.h_safe,
        runs: Vec::new(),
        curves: Vec::new(),
        terrain_note: None,
    })
}

/// The config error already names the file; keep the message single.
fn strip_prefix(msg: &str, file: &Path) -> String {
    let prefix = format!("{}: ", file.display());
    msg.strip_prefix(&prefix).unwrap_or(msg).to_string()
}

/// Read one plan.json; its `waypoints` (when the mission step wrote them)
/// come along.
pub fn load_plan(file: &Path) -> Result<Run, RenderError> {
    let text = read_bounded(file)?;
    let bad = |reason: String| RenderError::Input {
        file: file.to_path_buf(),
        reason,
    };
    let mut de = serde_json::Deserializer::from_slice(&text);
    let plan: PlanFile = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let key = e.path().to_string();
        bad(format!("key `{key}`: {}", e.into_inner()))
    })?;
    check_plan(&plan).map_err(bad)?;
    crate::mission::validate::validate_plan_record(&plan).map_err(|e| bad(e.to_string()))?;
    Ok(run_of(plan))
}

/// Largest plan.json rendered, bytes: a plan of the most samples and
/// control points a mission file allows takes a few megabytes.
pub const MAX_PLAN_BYTES: u64 = 32 * 1024 * 1024;

/// A plan.json's bytes, refusing one over [`MAX_PLAN_BYTES`] before
/// reading it.
fn read_bounded(file: &Path) -> Result<Vec<u8>, RenderError> {
    use std::io::Read;
    let read = |source| RenderError::Read {
        file: file.to_path_buf(),
        source,
    };
    let mut bytes = Vec::new();
    std::fs::File::open(file)
        .map_err(read)?
        .take(MAX_PLAN_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(read)?;
    if bytes.len() as u64 > MAX_PLAN_BYTES {
        return Err(RenderError::Input {
            file: file.to_path_buf(),
            reason: format!("larger than {MAX_PLAN_BYTES} bytes, not a plan.json"),
        });
    }
    Ok(bytes)
}

fn run_of(plan: PlanFile) -> Run {
    let waypoints = waypoints_of(&plan);
    Run {
        label: plan.algorithm.to_uppercase(),
        plan,
        waypoints,
    }
}

/// The mission items that have a map position, in mission order.
fn waypoints_of(plan: &PlanFile) -> Vec<Waypoint> {
    plan.waypoints
        .iter()
        .flatten()
        .filter_map(|w| {
            w.local.map(|local| Waypoint {
                index: w.index as u32,
                local,
            })
        })
        .collect()
}

/// What the views index into must be there.
fn check_plan(plan: &PlanFile) -> Result<(), String> {
    if plan.path.len() < 2 {
        return Err("key `path`: needs at least 2 samples".into());
    }
    let finite = |p: &[f64; 3]| p.iter().all(|v| v.is_finite());
    if !plan.path.iter().all(finite) || !finite(&plan.start) || !finite(&plan.goal) {
        return Err("key `path`: coordinates must be finite numbers".into());
    }
    let [sx, sy] = plan.terrain.size;
    if !(sx > 0.0 && sy > 0.0 && sx.is_finite() && sy.is_finite()) {
        return Err("key `terrain.size`: must be positive".into());
    }
    for (i, p) in plan.terrain.peaks.iter().enumerate() {
        if !(p.sigma_x > 0.0 && p.sigma_y > 0.0 && p.height.is_finite()) {
            return Err(format!(
                "key `terrain.peaks[{i}]`: sigma must be positive and height finite"
            ));
        }
    }
    Ok(())
}

/// A single run's own trace: entry i is the best after initialisation
/// (i = 0) and after iteration i, spread evenly over the evaluations used.
fn plan_curve(plan: &PlanFile, label: &str) -> Curve {
    let n = plan.convergence.len().max(1) as f64;
    Curve {
        label: label.to_string(),
        evals: (0..plan.convergence.len())
            .map(|i| plan.evaluations as f64 * (i as f64 + 1.0) / n)
            .collect(),
        best: plan.convergence.clone(),
        std: None,
        range: None,
    }
}

/// `runs` must not be empty (every caller has at least one).
fn scene_of_runs(input: &Path, source: Source, runs: Vec<Run>, curves: Vec<Curve>) -> Scene {
    let first = &runs[0].plan;
    let mut note = None;
    let differs: Vec<&str> = runs
        .iter()
        .filter(|r| r.plan.terrain != first.terrain)
        .map(|r| r.label.as_str())
        .collect();
    if !differs.is_empty() {
        note = Some(format!(
            "terrain of {} (seed {}); {} flew other terrains",
            runs[0].label,
            first.terrain_seed,
            differs.join(", ")
        ));
    }
    let terrain = first.ground().unwrap_or_else(|e| {
        note = Some(format!("ground not shown: {e}"));
        Ground::Peaks(first.terrain())
    });
    Scene {
        input: input.to_path_buf(),
        source,
        mission: first.mission.clone(),
        terrain_seed: first.terrain_seed,
        terrain,
        start: first.start,
        goal: first.goal,
        h_safe: first.settings.h_safe,
        curves,
        terrain_note: note,
        runs,
    }
}

/// A compare folder: best/ALGO.plan.json for the paths, convergence.csv
/// for mean and spread of the best fitness.
fn load_compare(dir: &Path) -> Result<Scene, RenderError> {
    let best = dir.join("best");
    let entries = std::fs::read_dir(&best).map_err(|source| RenderError::Read {
        file: best.clone(),
        source,
    })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.to_string_lossy().ends_with(".plan.json"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(RenderError::Input {
            file: best,
            reason: "no ALGO.plan.json files: not a `dhole compare` folder".into(),
        });
    }
    let mut runs = files
        .iter()
        .map(|f| load_plan(f))
        .collect::<Result<Vec<_>, _>>()?;
    let csv = dir.join("convergence.csv");
    let mut curves = if csv.exists() {
        read_convergence_csv(&csv)?
    } else {
        runs.iter().map(|r| plan_curve(&r.plan, &r.label)).collect()
    };
    // One colour per algorithm in every panel: order both like the CSV, then
    // any run the CSV lacks.
    let rank = |label: &str| {
        curves
            .iter()
            .position(|c| c.label == label)
            .unwrap_or(usize::MAX)
    };
    runs.sort_by_key(|r| rank(&r.label));
    curves.sort_by_key(|c| {
        runs.iter()
            .position(|r| r.label == c.label)
            .unwrap_or(usize::MAX)
    });
    Ok(scene_of_runs(dir, Source::Compare, runs, curves))
}

/// Parse convergence.csv (`algorithm,evaluations,mean_best,std_best,
/// min_best,max_best`, columns found by header name) into one curve per
/// algorithm, in order of first appearance.
pub fn read_convergence_csv(file: &Path) -> Result<Vec<Curve>, RenderError> {
    let text = std::fs::read_to_string(file).map_err(|source| RenderError::Read {
        file: file.to_path_buf(),
        source,
    })?;
    let bad = |reason: String| RenderError::Input {
        file: file.to_path_buf(),
        reason,
    };
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let header: Vec<&str> = match lines.next() {
        Some((_, h)) => h.split(',').map(str::trim).collect(),
        None => return Err(bad("empty file".into())),
    };
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| bad(format!("no `{name}` column in the header")))
    };
    let (ca, ce, cm) = (col("algorithm")?, col("evaluations")?, col("mean_best")?);
    let (cs, clo, chi) = (col("std_best")?, col("min_best")?, col("max_best")?);
    let mut curves: Vec<Curve> = Vec::new();
    for (i, line) in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let num = |c: usize, name: &str| -> Result<f64, RenderError> {
            cells
                .get(c)
                .and_then(|s| s.parse::<f64>().ok())
                .ok_or_else(|| bad(format!("line {}: `{name}` is not a number", i + 1)))
        };
        let label = cells
            .get(ca)
            .ok_or_else(|| bad(format!("line {}: no `algorithm`", i + 1)))?
            .to_uppercase();
        let (e, m, s) = (
            num(ce, "evaluations")?,
            num(cm, "mean_best")?,
            num(cs, "std_best")?,
        );
        let (lo, hi) = (num(clo, "min_best")?, num(chi, "max_best")?);
        let curve = match curves.iter_mut().position(|c| c.label == label) {
            Some(k) => &mut curves[k],
            None => {
                curves.push(Curve {
                    label,
                    evals: Vec::new(),
                    best: Vec::new(),
                    std: Some(Vec::new()),
                    range: Some((Vec::new(), Vec::new())),
                });
                let k = curves.len() - 1;
                &mut curves[k]
            }
        };
        curve.evals.push(e);
        curve.best.push(m);
        if let Some(sd) = curve.std.as_mut() {
            sd.push(s);
        }
        if let Some((l, h)) = curve.range.as_mut() {
            l.push(lo);
            h.push(hi);
        }
    }
    if curves.is_empty() {
        return Err(bad("no data rows".into()));
    }
    Ok(curves)
}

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

/// Register the embedded font once per process.
fn register_font() {
    static DONE: OnceLock<()> = OnceLock::new();
    DONE.get_or_init(|| {
        // The bytes are a font file compiled in and tested; failure here
        // would be a build defect, and text would then be missing, not wrong.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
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

/// Sizes shared by the views, scaled with the picture so text stays legible
/// at any size.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ink {
    /// Panel caption height, pixels.
    pub caption: f64,
    /// Axis description height, pixels.
    pub label: f64,
    /// Tick label height, pixels.
    pub tick: f64,
    /// Legend text height, pixels.
    pub legend: f64,
    /// Path line width, pixels.
    pub line: u32,
    /// Marker size, pixels.
    pub marker: i32,
    /// Bitmap back-end.
    pub raster: bool,
}

impl Ink {
    /// `grid` = (columns, rows) of panels on the picture.
    fn new((w, h): (u32, u32), grid: (u32, u32), raster: bool) -> Ink {
        // One panel of the overview is about 800 x 560 at the default size;
        // the same scale then applies to the panel as to a single view.
        let (pw, ph) = (w as f64 / grid.0 as f64, h as f64 / grid.1 as f64);
        let ph = if grid.1 == 1 && grid.0 > 1 {
            ph * 0.85 // the title takes a larger share of a single row
        } else {
            ph
        };
        let s = (pw / 800.0).min(ph / 560.0).clamp(0.5, 4.0);
        Ink {
            caption: 24.0 * s,
            label: 19.0 * s,
            tick: 16.0 * s,
            legend: 16.0 * s,
            line: (3.0 * s).round().max(1.0) as u32,
            marker: (9.0 * s).round().max(4.0) as i32,
            raster,
        }
    }

    pub(crate) fn font(&self, size: f64) -> TextStyle<'static> {
        (FAMILY, size).into_font().color(&BLACK)
    }
}

/// Colour of the i-th algorithm; avoids the start green and goal magenta.
pub(crate) fn series_colour(i: usize) -> RGBColor {
    const P: [RGBColor; 7] = [
        RGBColor(0, 90, 220),
        RGBColor(230, 110, 0),
        RGBColor(200, 20, 30),
        RGBColor(120, 60, 170),
        RGBColor(0, 160, 170),
        RGBColor(120, 80, 40),
        RGBColor(90, 90, 90),
    ];
    P[i % P.len()]
}

/// A legend swatch, for legends drawn outside a chart's plotting area.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Key {
    /// A path line.
    Line(RGBColor),
    /// The start triangle.
    Start,
    /// The goal square.
    Goal,
    /// An obstacle circle.
    Ring,
    /// Waypoint dots on their legs.
    Waypoint,
    /// A filled area.
    Fill(RGBAColor),
    /// A dashed line.
    Dashed(RGBAColor),
    /// A dot marking points.
    Dot(RGBColor),
    /// A vertical bar marking a distance.
    Bar(RGBColor),
}

/// Width and height of a legend box, pixels.
pub(crate) fn legend_size<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(Key, String)],
    k: &Ink,
) -> Result<(i32, i32), DrawError> {
    let font = k.font(k.legend);
    let mut w = 0;
    for (_, text) in entries {
        w = w.max(area.estimate_text_size(text, &font)?.0 as i32);
    }
    let row = (k.legend * 1.35) as i32;
    Ok((w + 48, row * entries.len() as i32 + 12))
}

/// Draw a legend box with its top-left corner at `at` (pixels in `area`).
pub(crate) fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    entries: &[(Key, String)],
    k: &Ink,
) -> Drawn {
    let (w, h) = legend_size(area, entries, k)?;
    let (x0, y0) = at;
    area.draw(&Rectangle::new(
        [(x0, y0), (x0 + w, y0 + h)],
        WHITE.mix(0.85).filled(),
    ))?;
    area.draw(&Rectangle::new(
        [(x0, y0), (x0 + w, y0 + h)],
        BLACK.mix(0.5).stroke_width(1),
    ))?;
    let row = (k.legend * 1.35) as i32;
    let font = k.font(k.legend).pos(plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Left,
        plotters::style::text_anchor::VPos::Center,
    ));
    for (i, (key, text)) in entries.iter().enumerate() {
        let y = y0 + 6 + row * i as i32 + row / 2;
        let x = x0 + 8;
        match *key {
            Key::Line(c) => area.draw(&PathElement::new(
                vec![(x, y), (x + 24, y)],
                c.stroke_width(3),
            ))?,
            Key::Start => area.draw(&TriangleMarker::new((x + 12, y), 7, START.filled()))?,
            Key::Goal => area.draw(&Rectangle::new(
                [(x + 6, y - 6), (x + 18, y + 6)],
                GOAL.filled(),
            ))?,
            Key::Ring => area.draw(&Circle::new((x + 12, y), 7, CYLINDER.stroke_width(2)))?,
            Key::Fill(c) => {
                area.draw(&Rectangle::new([(x, y - 6), (x + 24, y + 6)], c.filled()))?
            }
            Key::Dashed(c) => {
                area.draw(&PathElement::new(
                    vec![(x, y), (x + 9, y)],
                    c.stroke_width(2),
                ))?;
                area.draw(&PathElement::new(
                    vec![(x + 15, y), (x + 24, y)],
                    c.stroke_width(2),
                ))?;
            }
            Key::Dot(c) => area.draw(&Circle::new((x + 12, y), 5, c.filled()))?,
            Key::Bar(c) => area.draw(&PathElement::new(
                vec![(x + 12, y - 7), (x + 12, y + 7)],
                c.stroke_width(3),
            ))?,
            Key::Waypoint => {
                area.draw(&PathElement::new(
                    vec![(x, y), (x + 24, y)],
                    BLACK.stroke_width(2),
                ))?;
                area.draw(&Circle::new((x + 12, y), 5, WHITE.filled()))?;
                area.draw(&Circle::new((x + 12, y), 5, BLACK.stroke_width(2)))?;
            }
        }
        area.draw(&Text::new(text.clone(), (x + 34, y), font.clone()))?;
    }
    Ok(())
}

/// Start marker colour.
pub(crate) const START: RGBColor = RGBColor(0, 170, 0);
/// Goal marker colour.
pub(crate) const GOAL: RGBColor = RGBColor(220, 0, 220);
/// Obstacle cylinder colour.
pub(crate) const CYLINDER: RGBColor = RGBColor(60, 60, 60);

/// Terrain colour for a height fraction t in [0, 1]: lowland green through
/// tan and brown to a pale summit.
pub(crate) fn terrain_colour(t: f64) -> RGBColor {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [70.0, 140.0, 80.0]),
        (0.3, [160.0, 190.0, 110.0]),
        (0.55, [215.0, 185.0, 125.0]),
        (0.8, [160.0, 115.0, 80.0]),
        (1.0, [240.0, 235.0, 230.0]),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let k = STOPS.iter().rposition(|(s, _)| *s <= t).unwrap_or(0);
    let k = k.min(STOPS.len() - 2);
    let (t0, c0) = STOPS[k];
    let (t1, c1) = STOPS[k + 1];
    let f = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
    let mix = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    RGBColor(mix(c0[0], c1[0]), mix(c0[1], c1[1]), mix(c0[2], c1[2]))
}

/// Highest terrain point over a grid of the map, metres (at least 1).
pub(crate) fn terrain_max(terrain: &Ground) -> f64 {
    let [sx, sy] = terrain.size();
    let n = 120;
    let mut m: f64 = 1.0;
    for i in 0..=n {
        for j in 0..=n {
            let x = sx * i as f64 / n as f64;
            let y = sy * j as f64 / n as f64;
            m = m.max(terrain.height(x, y));
        }
    }
    m
}

/// Cumulative distance along a polyline, metres; first entry 0.
pub(crate) fn distances(points: &[[f64; 3]]) -> Vec<f64> {
    let mut d = Vec::with_capacity(points.len());
    let mut acc = 0.0;
    for (i, p) in points.iter().enumerate() {
        if i > 0 {
            let q = points[i - 1];
            acc += ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
        }
        d.push(acc);
    }
    d
}

/// The interior sample with least height above the analytic terrain: its
/// index and clearance (metres), as plan.json's `min_clearance_m` counts it.
pub(crate) fn min_clearance(terrain: &Ground, path: &[[f64; 3]]) -> Option<(usize, f64)> {
    (1..path.len().saturating_sub(1))
        .map(|i| {
            let [x, y, z] = path[i];
            (i, z - terrain.height(x, y))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// The series legend of a chart, as every view draws it: top right, over a
/// light background.
pub(crate) fn draw_series_legend<'a, DB, CT>(chart: &mut ChartContext<'a, DB, CT>, k: &Ink) -> Drawn
where
    DB: DrawingBackend + 'a,
    CT: plotters::coord::CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FAMILY, k.legend).into_font())
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.5))
        .draw()?;
    Ok(())
}

/// The grid and axes of a chart against distance along the path, with the
/// y axis described by `y_desc` and labelled with `y_decimals` decimals.
pub(crate) fn draw_along_path_mesh<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    k: &Ink,
    y_desc: &str,
    y_decimals: usize,
) -> Drawn {
    chart
        .configure_mesh()
        .x_desc("distance along path (m)")
        .y_desc(y_desc)
        .axis_desc_style(k.font(k.label))
        .label_style(k.font(k.tick))
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.y_decimals$}"))
        .light_line_style(BLACK.mix(0.04))
        .bold_line_style(BLACK.mix(0.12))
        .draw()?;
    Ok(())
}

/// A (lo, hi) range with a little headroom, never empty.
pub(crate) fn padded(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
    let (lo, hi) = if lo.is_finite() && hi.is_finite() {
        (lo, hi)
    } else {
        (0.0, 1.0)
    };
    let span = (hi - lo).abs().max(1e-9);
    (lo - span * frac, hi + span * frac)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A straight level path at 20 m over one 15 m peak between its first
    /// and second interior samples: the samples see 20 m of clearance, the
    /// curve passes 5 m above the summit.
    pub(crate) fn plan_over_a_peak() -> PlanFile {
        let mut plan: PlanFile = serde_json::from_value(serde_json::json!({
            "format": 1, "mission": "t", "algorithm": "idoa", "seed": 1, "terrain_seed": 1,
            "evaluations": 10, "iterations": 1, "runtime_s": 0.1, "evals_per_s": 100.0,
            "fitness": {"total": 1.0, "length": 1.0, "safety": 0.0, "smoothness": 0.0, "loop_penalty": 0.0},
            "settings": {"weights": [0.3, 0.4, 0.3], "h_safe": 10.0, "d_min": 5.0, "r_max": 2.0,
                         "obstacle_band": 3.0, "samples": 5, "z_bounds": [0.0, 100.0]},
            "metrics": {"path_length_m": 100.0, "straight_line_m": 100.0, "mean_curvature": 0.0,
                        "min_clearance_m": 20.0, "collision_free": true, "margin_ok": true},
            "convergence": [2.0, 1.0],
            "start": [0.0, 50.0, 20.0], "goal": [100.0, 50.0, 20.0],
            "control_points": [[25.0, 50.0, 20.0], [50.0, 50.0, 20.0], [75.0, 50.0, 20.0]],
            "path": [],
            "terrain": {"size": [100.0, 100.0], "model": "analytic", "grid_step": 0.5,
                        "peaks": [{"kind": "peak", "x": 35.0, "y": 50.0, "height": 15.0,
                                   "sigma_x": 3.0, "sigma_y": 3.0}]}
        }))
        .expect("test plan");
        plan.path = plan
            .spline()
            .sample(5)
            .into_iter()
            .map(|p| [p.x, p.y, p.z])
            .collect();
        // The peak midway between samples 1 and 2, > 3 sigma from both.
        let mid = (plan.path[1][0] + plan.path[2][0]) / 2.0;
        assert!(plan.path[2][0] - mid > 9.0);
        plan.terrain.peaks[0].x = mid;
        plan
    }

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
    fn embedded_font_parses_and_measures_text() {
        register_font();
        let style = (FAMILY, 20.0).into_font();
        let (w, h) = style.box_size("distance (m)").unwrap();
        assert!(w > 50, "text has width: {w}");
        assert!(h > 5, "text has height: {h}");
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

    #[test]
    fn terrain_colours_run_from_green_to_pale() {
        assert_eq!(terrain_colour(0.0), RGBColor(70, 140, 80));
        assert_eq!(terrain_colour(1.0), RGBColor(240, 235, 230));
        assert_eq!(terrain_colour(f64::NAN), terrain_colour(0.0));
        assert_ne!(terrain_colour(0.4), terrain_colour(0.6));
    }

    #[test]
    fn convergence_csv_groups_rows_by_algorithm() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("convergence.csv");
        std::fs::write(
            &f,
            "algorithm,evaluations,mean_best,std_best,min_best,max_best\n\
             idoa,50,40,2,38,43\nidoa,100,35,1,34,36\ndoa,50,42,3,39,46\n",
        )
        .unwrap();
        let c = read_convergence_csv(&f).unwrap();
        assert_eq!(c.len(), 2);
        assert_eq!(c[0].label, "IDOA");
        assert_eq!(c[0].evals, vec![50.0, 100.0]);
        assert_eq!(c[0].range.as_ref().unwrap().1, vec![43.0, 36.0]);
        assert_eq!(c[1].best, vec![42.0]);
    }

    #[test]
    fn convergence_csv_errors_name_the_line() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("convergence.csv");
        std::fs::write(
            &f,
            "algorithm,evaluations,mean_best,std_best,min_best,max_best\nidoa,50,x,2,38,43\n",
        )
        .unwrap();
        let e = read_convergence_csv(&f).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("mean_best"), "{e}");
        std::fs::write(&f, "algorithm,evaluations\n").unwrap();
        let e = read_convergence_csv(&f).unwrap_err().to_string();
        assert!(e.contains("mean_best"), "{e}");
    }

    #[test]
    fn distances_accumulate() {
        let d = distances(&[[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [3.0, 4.0, 2.0]]);
        assert_eq!(d, vec![0.0, 5.0, 7.0]);
    }
}
