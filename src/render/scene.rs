//! What is drawn: a plan.json, a mission file (the terrain alone) or a
//! `dhole compare` folder loaded into one [`Scene`], and the measures the
//! views take of it.
//!
//! Loading either yields a scene every view can index into (a plan has at
//! least two finite path samples, a positive map size and positive peak
//! widths) or a [`RenderError`] naming the file; nothing is drawn from a
//! half-read input. Coordinates are local [x east, y north, z up], metres.

use super::{RenderError, View};
use crate::config;
use crate::plan::{PlanRecord, Site};
use crate::terrain::{Ground, Surface};
use std::path::{Path, PathBuf};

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
    pub plan: PlanRecord,
    /// Mission waypoints, empty when plan.json has none.
    pub waypoints: Vec<Waypoint>,
}

/// A best-fitness curve.
#[derive(Debug, Clone)]
pub(crate) struct ConvergenceCurve {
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
    pub(crate) curves: Vec<ConvergenceCurve>,
    /// Set when a compare folder's best runs flew over different terrains.
    pub terrain_note: Option<String>,
    /// A flown track drawn over the plan (`dhole track`): map points
    /// [x, y, z], metres, in flight order; empty when there is none.
    pub flown: Vec<[f64; 3]>,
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
    pub fn of_plan(file: &Path, plan: PlanRecord) -> Scene {
        let run = run_of(plan);
        let curve = plan_curve(&run.plan, &run.label);
        scene_of_runs(file, Source::Plan, vec![run], vec![curve])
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
        flown: Vec::new(),
    })
}

/// The config error already names the file; keep the message single.
fn strip_prefix(msg: &str, file: &Path) -> String {
    let prefix = format!("{}: ", file.display());
    msg.strip_prefix(&prefix).unwrap_or(msg).to_string()
}

/// Read one plan.json; its `waypoints` (when the mission step wrote them)
/// come along.
pub(crate) fn load_plan(file: &Path) -> Result<Run, RenderError> {
    let text = read_bounded(file)?;
    let bad = |reason: String| RenderError::Input {
        file: file.to_path_buf(),
        reason,
    };
    let mut de = serde_json::Deserializer::from_slice(&text);
    let plan: PlanRecord = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let key = e.path().to_string();
        bad(format!("key `{key}`: {}", e.into_inner()))
    })?;
    crate::plan::validate_plan_record(&plan).map_err(|e| bad(e.to_string()))?;
    Ok(run_of(plan))
}

/// Largest plan.json rendered, bytes: a plan of the most samples and
/// control points a mission file allows takes a few megabytes.
pub(crate) const MAX_PLAN_BYTES: u64 = 32 * 1024 * 1024;

/// A plan.json's bytes, refusing one over [`MAX_PLAN_BYTES`] before
/// reading it.
fn read_bounded(file: &Path) -> Result<Vec<u8>, RenderError> {
    use std::io::Read;
    let read = |source| RenderError::Read {
        file: file.to_path_buf(),
        source,
    };
    let mut bytes = Vec::new();
    crate::util::input::open_regular_file(file)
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

fn run_of(plan: PlanRecord) -> Run {
    let waypoints = waypoints_of(&plan);
    Run {
        label: plan.algorithm.to_uppercase(),
        plan,
        waypoints,
    }
}

/// The mission items that have a map position, in mission order.
fn waypoints_of(plan: &PlanRecord) -> Vec<Waypoint> {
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

/// A single run's own trace: entry i is the best after initialisation
/// (i = 0) and after iteration i, spread evenly over the evaluations used.
fn plan_curve(plan: &PlanRecord, label: &str) -> ConvergenceCurve {
    let n = plan.convergence.len().max(1) as f64;
    ConvergenceCurve {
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
fn scene_of_runs(
    input: &Path,
    source: Source,
    runs: Vec<Run>,
    curves: Vec<ConvergenceCurve>,
) -> Scene {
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
        Ground::flat(first.terrain.size)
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
        flown: Vec::new(),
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
pub(crate) fn read_convergence_csv(file: &Path) -> Result<Vec<ConvergenceCurve>, RenderError> {
    let bad = |reason: String| RenderError::Input {
        file: file.to_path_buf(),
        reason,
    };
    let text = String::from_utf8(read_bounded(file)?).map_err(|e| {
        bad(format!(
            "not UTF-8 text (byte {})",
            e.utf8_error().valid_up_to()
        ))
    })?;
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
    let mut curves: Vec<ConvergenceCurve> = Vec::new();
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
                curves.push(ConvergenceCurve {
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

/// Highest terrain point over a grid of the map, metres (at least 1).
pub(crate) fn terrain_max(terrain: &Ground) -> f64 {
    let [sx, sy] = terrain.size();
    let n = 120;
    let mut m: f64 = 1.0;
    for i in 0..=n {
        for j in 0..=n {
            let x = sx * i as f64 / n as f64;
            let y = sy * j as f64 / n as f64;
            // Where a DEM has no data the height is infinite: no top.
            let h = terrain.height(x, y);
            if h.is_finite() {
                m = m.max(h);
            }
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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A straight level path at 20 m over one 15 m peak between its first
    /// and second interior samples: the samples see 20 m of clearance, the
    /// curve passes 5 m above the summit.
    pub(crate) fn plan_over_a_peak() -> PlanRecord {
        let mut plan: PlanRecord = serde_json::from_value(serde_json::json!({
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
