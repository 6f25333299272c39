//! Terrain-frame legs as ArduPilot flies them.
//!
//! A waypoint in MAV_FRAME_GLOBAL_TERRAIN_ALT holds a height above the
//! vehicle's own terrain, and ArduCopter (AC_WPNav with terrain
//! altitudes) flies the leg to it at
//!
//! ```text
//! altitude_amsl(p) = T_vehicle(p) + offset + lerp(agl_from, agl_to, fraction along the leg)
//! ```
//!
//! where `T_vehicle` is the firmware's grid over the heights dhole gives
//! it and `offset` AP_Terrain's reference offset (see
//! [`crate::apterrain::vehicle`]). The leg therefore follows the grid's
//! idea of the ground, not a straight line in AMSL, and not the exact
//! ground either: between the nodes of a 100 m grid it passes metres
//! closer to a ridge than its waypoints' heights above terrain say.
//!
//! This module samples such legs ([`flown_legs`]: at most
//! [`FLOWN_STEP_M`] apart and at every grid-line crossing), judges them
//! against the exact ground, the obstacles and the AGL ceiling
//! ([`check_flown`]), and raises their ends, or splits them, until they
//! keep h_safe as flown ([`repair_flown`]).
//!
//! The height of a flown point over the map is written
//! `ground + vehicle_error + lerp(z - base)` per sample: `ground` is the
//! exact ground's map height there, `vehicle_error` the vehicle's
//! corrected terrain less the exact ground (both AMSL, at the sample's
//! latitude and longitude), and `z - base` each end's height above the
//! terrain as written (for an end that is not itself in the terrain
//! frame, its height above the vehicle's terrain, which ArduPilot takes
//! as the leg's start). Raising an end raises the whole flown leg
//! linearly, which is what makes the repair a lift of the two ends.

use super::vehicle::{VehicleTerrain, VehicleTerrainError, DEFAULT_OFFSET_MAX_M};
use super::{HeightSource, Placement};
use crate::mission::check::{
    ceiling, flight_points, leg_cylinder_crossings, leg_margin, FlightPoint, Rule, Surroundings,
    Violation, EPS,
};
use crate::mission::limits::VehicleConfig;
use crate::mission::model::{Anchor, Item, MapPoint, Mission, Position};
use crate::mission::repair::{least_lift, repair, RepairReport};
use crate::terrain::obstacles::{Obstacle, Top};
use crate::terrain::{Ground, Surface};

/// Longest distance between samples of a flown leg, metres. The grid's
/// terrain is bilinear within a square and the exact ground is sampled
/// too, so a metre finds the lowest point to within the ground's slope
/// over a metre; grid-line crossings are sampled besides.
pub const FLOWN_STEP_M: f64 = 1.0;
/// Extra height a flown repair gives above the bare requirement, metres.
const SLACK_M: f64 = 0.02;
/// Rounds of flown repair (lifts, splits, slope limits) before giving up.
const MAX_ROUNDS: usize = 12;

/// Why a terrain-frame leg cannot be judged as flown.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FlownError {
    /// The vehicle's terrain is not known there.
    #[error(transparent)]
    Vehicle(#[from] VehicleTerrainError),
    /// The exact ground has no height at a sample.
    #[error("the ground has no height at lat {lat:.7}, lon {lon:.7}")]
    NoGround {
        /// Degrees.
        lat: f64,
        /// Degrees.
        lon: f64,
    },
}

/// The exact ground of a [`Ground`] as heights AMSL at WGS84 positions:
/// the DEM (plus the plan's shift) or the Gaussian terrain through the
/// anchor; refused where there is no data.
pub struct GroundHeights<'a> {
    ground: &'a Ground,
    anchor: Anchor,
}

impl<'a> GroundHeights<'a> {
    /// The heights of `ground`, whose map `anchor` places on the earth.
    pub fn new(ground: &'a Ground, anchor: Anchor) -> GroundHeights<'a> {
        GroundHeights { ground, anchor }
    }
}

impl HeightSource for GroundHeights<'_> {
    fn height_amsl(&self, lat_deg: f64, lon_deg: f64) -> Option<f64> {
        let h = match self.ground {
            Ground::Dem(w) => w.ground.dem().height(lat_deg, lon_deg).ok()? + w.ground.shift(),
            Ground::Peaks(t) => {
                let m = self.anchor.to_map(crate::frames::Geodetic {
                    lat_deg,
                    lon_deg,
                    height_m: self.anchor.home().alt_amsl,
                });
                let z = t.height(m.x, m.y);
                self.anchor.to_geodetic(MapPoint { z, ..m }).height_m
            }
        };
        h.is_finite().then_some(h)
    }
}

/// The vehicle's terrain over a plan's exact ground, with the reference
/// offset of a vehicle armed at the plan's home.
pub struct FlownTerrain<'a> {
    heights: &'a dyn HeightSource,
    vehicle: VehicleTerrain<'a>,
    offset: f64,
}

impl<'a> FlownTerrain<'a> {
    /// The grid of `heights` every `spacing` metres placed by `placement`,
    /// offset for home `anchor.home()` (TERRAIN_OFS_MAX at its default).
    pub fn new(
        heights: &'a dyn HeightSource,
        spacing: u16,
        placement: Placement,
        anchor: &Anchor,
    ) -> Result<FlownTerrain<'a>, FlownError> {
        let vehicle = VehicleTerrain::new(heights, spacing, placement)?;
        let offset = vehicle.reference_offset(anchor.home(), DEFAULT_OFFSET_MAX_M)?;
        Ok(FlownTerrain {
            heights,
            vehicle,
            offset,
        })
    }

    /// The reference offset, metres.
    pub fn offset(&self) -> f64 {
        self.offset
    }

    /// The vehicle's terrain model.
    pub fn vehicle(&self) -> &VehicleTerrain<'a> {
        &self.vehicle
    }

    /// The vehicle's corrected terrain height less the exact ground at
    /// (lat, lon), metres: how much higher the vehicle thinks the ground is.
    pub fn error_at(&self, lat: f64, lon: f64) -> Result<f64, FlownError> {
        let t = self.vehicle.height_amsl(lat, lon)?;
        let g = self
            .heights
            .height_amsl(lat, lon)
            .ok_or(FlownError::NoGround { lat, lon })?;
        Ok(t + self.offset - g)
    }

    /// Describes the model for messages.
    pub fn describe(&self) -> String {
        format!(
            "as flown in the terrain frame over the vehicle's {} m grid, reference offset {:+.2} m",
            self.vehicle.spacing(),
            self.offset
        )
    }
}

/// One sample of a flown leg.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlownSample {
    /// Fraction along the leg (horizontal).
    pub t: f64,
    /// Map east, metres.
    pub x: f64,
    /// Map north, metres.
    pub y: f64,
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
    /// The exact ground's map height here, metres.
    pub ground: f64,
    /// The vehicle's corrected terrain less the exact ground here, metres.
    pub error: f64,
}

/// A terrain-frame leg, sampled.
#[derive(Debug, Clone, PartialEq)]
pub struct FlownLeg {
    /// Index of the leg among the mission's legs (flight points `leg`
    /// to `leg + 1`).
    pub leg: usize,
    /// Item the leg starts at (1-based).
    pub from_item: usize,
    /// Item the leg flies to (1-based).
    pub to_item: usize,
    /// Map height each end's height above terrain is counted from:
    /// `z - base` is the end's terrain-frame altitude.
    pub base: [f64; 2],
    /// The samples, `t` ascending from 0 to 1.
    pub samples: Vec<FlownSample>,
}

impl FlownLeg {
    /// The flown map height at sample `s` with the ends at `za`, `zb`.
    pub fn z_at(&self, s: &FlownSample, za: f64, zb: f64) -> f64 {
        let agl = (1.0 - s.t) * (za - self.base[0]) + s.t * (zb - self.base[1]);
        s.ground + s.error + agl
    }

    /// The flown point of sample `s` with the ends at `za`, `zb`.
    pub fn point_at(&self, s: &FlownSample, za: f64, zb: f64) -> MapPoint {
        MapPoint {
            x: s.x,
            y: s.y,
            z: self.z_at(s, za, zb),
        }
    }
}

/// Fractions of the leg a-b at which it crosses the vehicle's grid lines
/// (taking the grid coordinates linear along a leg, which they are to
/// well under a centimetre over a few kilometres).
fn grid_crossings(model: &FlownTerrain<'_>, ga: (f64, f64), gb: (f64, f64)) -> Vec<f64> {
    let vt = model.vehicle();
    let (pa, pb) = (vt.grid_position(ga.0, ga.1), vt.grid_position(gb.0, gb.1));
    if pa.degree != pb.degree {
        return Vec::new();
    }
    let mut out = Vec::new();
    for (a, b) in [(pa.north, pb.north), (pa.east, pb.east)] {
        let (lo, hi) = (a.min(b), a.max(b));
        if hi - lo < 1e-12 {
            continue;
        }
        let mut k = lo.floor() + 1.0;
        while k < hi && out.len() < 100_000 {
            out.push((k - a) / (b - a));
            k += 1.0;
        }
    }
    out
}

/// The terrain-frame legs of `mission`, sampled: the legs whose end item
/// (index into `mission.items`) `terrain_frame` says is in the terrain
/// frame, over `surface` (the exact ground, map heights).
pub fn flown_legs(
    mission: &Mission,
    surface: &dyn Surface,
    model: &FlownTerrain<'_>,
    terrain_frame: &(dyn Fn(usize) -> bool + Sync),
) -> Result<Vec<FlownLeg>, FlownError> {
    let pts = flight_points(mission);
    let anchor = &mission.anchor;
    let geo = |x: f64, y: f64, z: f64| {
        let g = anchor.to_geodetic(MapPoint { x, y, z });
        (g.lat_deg, g.lon_deg)
    };
    // Each leg on its own, on the cores there are; in leg order, the
    // first leg that cannot be sampled is the one named.
    let leg_of = |leg: usize| -> Result<Option<FlownLeg>, FlownError> {
        let (a, b) = (pts[leg], pts[leg + 1]);
        let flies_terrain = matches!(
            mission.items[b.index],
            Item::Waypoint { .. } | Item::LoiterTime { .. }
        ) && terrain_frame(b.index);
        if !flies_terrain {
            return Ok(None);
        }
        let base_of = |p: &FlightPoint| -> Result<f64, FlownError> {
            let pos: Option<Position> = mission.items[p.index].position();
            let g = pos.map_or_else(|| surface.height(p.at.x, p.at.y), |q| q.ground);
            if terrain_frame(p.index) {
                Ok(g)
            } else {
                let (lat, lon) = geo(p.at.x, p.at.y, g);
                Ok(g + model.error_at(lat, lon)?)
            }
        };
        let base = [base_of(&a)?, base_of(&b)?];
        let len = a.at.horizontal_distance(b.at);
        let n = ((len / FLOWN_STEP_M).ceil() as usize).clamp(1, 1_000_000);
        let mut ts: Vec<f64> = (0..=n).map(|k| k as f64 / n as f64).collect();
        ts.extend(grid_crossings(
            model,
            geo(a.at.x, a.at.y, a.at.z),
            geo(b.at.x, b.at.y, b.at.z),
        ));
        ts.sort_by(f64::total_cmp);
        ts.dedup_by(|p, q| (*p - *q).abs() < 1e-9);
        let mut samples = Vec::with_capacity(ts.len());
        for t in ts {
            let (x, y) = (
                a.at.x + t * (b.at.x - a.at.x),
                a.at.y + t * (b.at.y - a.at.y),
            );
            let ground = surface.height(x, y);
            let (lat, lon) = geo(x, y, ground);
            if !ground.is_finite() {
                return Err(FlownError::NoGround { lat, lon });
            }
            let error = model.error_at(lat, lon)?;
            samples.push(FlownSample {
                t,
                x,
                y,
                lat,
                lon,
                ground,
                error,
            });
        }
        Ok(Some(FlownLeg {
            leg,
            from_item: a.item,
            to_item: b.item,
            base,
            samples,
        }))
    };
    use rayon::prelude::*;
    let legs: Vec<_> = (0..pts.len().saturating_sub(1))
        .into_par_iter()
        .map(leg_of)
        .collect();
    legs.into_iter().filter_map(Result::transpose).collect()
}

/// The surface a flown point must keep its clearance over at (x, y): the
/// exact ground, or an obstacle cylinder's or a data shape's top if
/// higher; and whether an obstacle sets it.
fn top_at(world: &Surroundings<'_>, shapes: &[Obstacle], x: f64, y: f64) -> (f64, bool) {
    let (mut top, mut obstacle) = ceiling(world, x, y);
    for o in shapes {
        if let Top::At(h) = o.top {
            if h > top && o.footprint.contains([x, y]) {
                top = h;
                obstacle = true;
            }
        }
    }
    (top, obstacle)
}

/// The judgment of a mission's terrain-frame legs as flown.
#[derive(Debug, Clone, PartialEq)]
pub struct FlownCheck {
    /// Every rule broken, one per leg and rule.
    pub violations: Vec<Violation>,
    /// Items of the legs judged as flown (the item each leg flies to).
    pub legs: Vec<usize>,
    /// Least flown clearance over the terrain or an obstacle top, metres,
    /// and the item whose leg has it.
    pub min_clearance: Option<(f64, usize)>,
    /// Samples taken.
    pub samples: usize,
}

/// Judge the flown `legs` of `mission`: clearance `h_safe` above the
/// exact ground, cylinders and data shapes (`shapes`) at every sample (a
/// leg touching the start or the goal held to the lower of h_safe and that
/// point's own clearance, as the straight-leg check does), and no higher
/// than `max_agl` above the ground when given (the first and last legs
/// allowed their end's own height).
pub fn check_flown(
    mission: &Mission,
    legs: &[FlownLeg],
    world: &Surroundings<'_>,
    shapes: &[Obstacle],
    h_safe: f64,
    max_agl: Option<f64>,
    model: &FlownTerrain<'_>,
) -> FlownCheck {
    let pts = flight_points(mission);
    let mut out = FlownCheck {
        violations: Vec::new(),
        legs: legs.iter().map(|l| l.to_item).collect(),
        min_clearance: None,
        samples: 0,
    };
    let how = model.describe();
    for l in legs {
        let (za, zb) = (pts[l.leg].at.z, pts[l.leg + 1].at.z);
        let margin = leg_margin(world, h_safe, &pts, l.leg);
        let mut limit = max_agl.unwrap_or(f64::INFINITY);
        let agl = |p: MapPoint| p.z - world.surface.height(p.x, p.y);
        if l.leg == 0 {
            limit = limit.max(agl(pts[0].at));
        }
        if l.leg + 2 == pts.len() {
            limit = limit.max(agl(pts[pts.len() - 1].at));
        }
        let mut lowest: Option<(f64, bool, &FlownSample)> = None;
        let mut highest: Option<(f64, &FlownSample)> = None;
        let mut samples: Vec<FlownSample> = l.samples.clone();
        // Where the leg enters and leaves a cylinder, judged just inside.
        for (t, _) in leg_cylinder_crossings(world, pts[l.leg].at, pts[l.leg + 1].at) {
            if let Some(s) = nearest_sample(&l.samples, t) {
                samples.push(FlownSample {
                    t,
                    x: pts[l.leg].at.x + t * (pts[l.leg + 1].at.x - pts[l.leg].at.x),
                    y: pts[l.leg].at.y + t * (pts[l.leg + 1].at.y - pts[l.leg].at.y),
                    ..*s
                });
            }
        }
        for s in &samples {
            out.samples += 1;
            let z = l.z_at(s, za, zb);
            let (top, obstacle) = top_at(world, shapes, s.x, s.y);
            let c = z - top;
            if lowest.is_none_or(|(lc, _, _)| c < lc) {
                lowest = Some((c, obstacle, s));
            }
            let h = z - s.ground;
            if highest.is_none_or(|(hh, _)| h > hh) {
                highest = Some((h, s));
            }
        }
        if let Some((c, obstacle, s)) = lowest {
            if out.min_clearance.is_none_or(|(m, _)| c < m) {
                out.min_clearance = Some((c, l.to_item));
            }
            if c < margin - EPS {
                out.violations.push(Violation {
                    item: l.to_item,
                    rule: Rule::clearance(obstacle),
                    measured: c,
                    limit: margin,
                    detail: format!(
                        "leg from item {} {how}: {:.2} m short at lat {:.6}, lon {:.6}",
                        l.from_item,
                        margin - c,
                        s.lat,
                        s.lon
                    ),
                });
            }
        }
        if let Some((h, s)) = highest {
            if h > limit + EPS {
                out.violations.push(Violation {
                    item: l.to_item,
                    rule: Rule::AglCeiling,
                    measured: h,
                    limit,
                    detail: format!(
                        "leg from item {} {how}: highest at lat {:.6}, lon {:.6}",
                        l.from_item, s.lat, s.lon
                    ),
                });
            }
        }
    }
    out
}

/// The (t, amount) pair of `v` with the largest positive amount, the
/// first of equals; (0, 0) when none is positive.
fn largest(v: &[(f64, f64)]) -> (f64, f64) {
    v.iter()
        .copied()
        .fold((0.0, 0.0), |w, d| if d.1 > w.1 { d } else { w })
}

/// The sample nearest fraction `t`.
fn nearest_sample(samples: &[FlownSample], t: f64) -> Option<&FlownSample> {
    samples
        .iter()
        .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
}

/// A leg to split: its index, the fraction of its worst shortfall, and
/// the lift of its ends that would have fixed it (had the ceiling allowed).
type Split = (usize, f64, Option<(f64, f64)>);

/// What the flown repair did.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FlownRepair {
    /// (item number at the end, lift in metres) of every raise.
    pub lifted: Vec<(usize, f64)>,
    /// (item number, metres) of every waypoint lowered to keep a leg
    /// under the ceiling as flown (never below its clearance).
    pub lowered: Vec<(usize, f64)>,
    /// Waypoints inserted to split a leg (item numbers when inserted).
    pub inserted: Vec<usize>,
    /// Rounds run.
    pub rounds: usize,
    /// Whether every flown leg keeps its clearance and ceiling at the end.
    pub resolved: bool,
}

/// Raise `mission`'s waypoints (and split legs) until its terrain-frame
/// legs keep `h_safe` as flown over `model`, and lower them (never below
/// that clearance, or split the leg) where a leg rises above `max_agl`
/// as flown,
/// keeping the vehicle's climb and descent limits (the slope propagation
/// of [`repair`], which only raises). Every positioned item is taken to
/// be in the terrain frame, as `lower` writes a mission for
/// `alt_ref = "terrain"`. Each waypoint keeps its map position, so its
/// height above terrain as written stays its altitude less the ground
/// there. `d_min` is the least spacing an inserted waypoint keeps from
/// the ends of the leg it splits.
#[allow(clippy::too_many_arguments)]
pub fn repair_flown(
    mission: &mut Mission,
    world: &Surroundings<'_>,
    shapes: &[Obstacle],
    h_safe: f64,
    max_agl: Option<f64>,
    vehicle: &VehicleConfig,
    d_min: f64,
    model: &FlownTerrain<'_>,
) -> Result<(FlownRepair, RepairReport), FlownError> {
    let mut report = FlownRepair::default();
    let mut slopes = RepairReport::default();
    let all = |_: usize| true;
    for round in 0..MAX_ROUNDS {
        report.rounds = round + 1;
        let legs = flown_legs(mission, world.surface, model, &all)?;
        let pts = flight_points(mission);
        if pts.len() < 2 {
            report.resolved = true;
            break;
        }
        let last = pts.len() - 1;
        if round == 0 {
            // The goal is the user's point: where the vehicle's terrain
            // lies below the ground there, its height above terrain is
            // raised by the difference, so that it is flown where it was
            // planned (never lowered: the clearance is the user's).
            if let Some(l) = legs.iter().find(|l| l.leg + 1 == last) {
                if let (
                    Some(s),
                    Item::Waypoint { at, lift_m } | Item::LoiterTime { at, lift_m, .. },
                ) = (l.samples.last(), &mut mission.items[pts[last].index])
                {
                    let d = -s.error + SLACK_M;
                    if d > SLACK_M + EPS {
                        at.map.z += d;
                        *lift_m += d;
                        report.lifted.push((pts[last].item, d));
                        continue;
                    }
                }
            }
        }
        let movable_at: Vec<bool> = (0..pts.len())
            .map(|i| {
                i != 0
                    && i != last
                    && matches!(
                        mission.items[pts[i].index],
                        Item::Waypoint { .. } | Item::LoiterTime { .. }
                    )
            })
            .collect();
        let movable = |i: usize| movable_at[i];
        let mut lift = vec![0.0f64; pts.len()];
        let mut lower = vec![0.0f64; pts.len()];
        let mut splits: Vec<Split> = Vec::new();
        let mut short = false;
        for l in &legs {
            let (za, zb) = (pts[l.leg].at.z, pts[l.leg + 1].at.z);
            let margin = leg_margin(world, h_safe, &pts, l.leg);
            let mut limit = max_agl.unwrap_or(f64::INFINITY);
            if l.leg == 0 {
                limit = limit.max(pts[0].at.z - world.surface.height(pts[0].at.x, pts[0].at.y));
            }
            if l.leg + 1 == last {
                limit = limit
                    .max(pts[last].at.z - world.surface.height(pts[last].at.x, pts[last].at.y));
            }
            let (fa, fb) = (!movable(l.leg), !movable(l.leg + 1));
            let deficits: Vec<(f64, f64)> = l
                .samples
                .iter()
                .map(|s| {
                    let top = top_at(world, shapes, s.x, s.y).0;
                    let slack =
                        SLACK_M * if fa { s.t } else { 1.0 } * if fb { 1.0 - s.t } else { 1.0 };
                    (s.t, top + margin + slack - l.z_at(s, za, zb))
                })
                .collect();
            let worst = largest(&deficits);
            if worst.1 <= EPS {
                // Clear as flown; over the ceiling where the vehicle's
                // terrain lies above the ground? Then lower the ends by
                // the least amount that brings it under, as long as the
                // clearance holds, or split the leg there.
                if !limit.is_finite() {
                    continue;
                }
                let excess: Vec<(f64, f64)> = l
                    .samples
                    .iter()
                    .map(|s| (s.t, l.z_at(s, za, zb) - s.ground - (limit - SLACK_M)))
                    .collect();
                let over = largest(&excess);
                if over.1 <= EPS {
                    continue;
                }
                short = true;
                let fix = least_lift(&excess, fa, fb);
                let clear = |a: f64, b: f64| {
                    deficits
                        .iter()
                        .all(|&(t, d)| d + (1.0 - t) * a + t * b <= EPS)
                };
                match fix {
                    Some((a, b)) if clear(a, b) => {
                        lower[l.leg] = lower[l.leg].max(a);
                        lower[l.leg + 1] = lower[l.leg + 1].max(b);
                    }
                    _ => splits.push((l.leg, over.0, None)),
                }
                continue;
            }
            short = true;
            let fits = |a: f64, b: f64| {
                l.samples
                    .iter()
                    .all(|s| l.z_at(s, za + a, zb + b) - s.ground <= limit - SLACK_M)
            };
            let fix = least_lift(&deficits, fa, fb);
            match fix {
                Some((a, b)) if fits(a, b) => {
                    lift[l.leg] = lift[l.leg].max(a);
                    lift[l.leg + 1] = lift[l.leg + 1].max(b);
                }
                _ => splits.push((l.leg, worst.0, fix)),
            }
        }
        if !short {
            report.resolved = true;
            break;
        }
        // Splits first (they renumber items after them), from the last.
        splits.sort_by_key(|q| std::cmp::Reverse(q.0));
        let mut split_any = false;
        for (leg, t, fix) in splits {
            let (a, b) = (pts[leg], pts[leg + 1]);
            let len = a.at.horizontal_distance(b.at);
            if len < 2.0 * d_min + 2.0 * EPS {
                // Too short to split: the clearance comes first, the
                // ceiling is then the verdict's to judge.
                if let Some((da, db)) = fix {
                    lift[leg] = lift[leg].max(da);
                    lift[leg + 1] = lift[leg + 1].max(db);
                }
                continue;
            }
            let lo = (d_min + EPS) / len;
            let t = t.clamp(lo, 1.0 - lo);
            let p = a.at.lerp(b.at, t);
            let g = world.surface.height(p.x, p.y);
            // The new waypoint sits on the straight leg; the next round
            // lifts it as one end of the two halves.
            let at = Position::new(p, g);
            mission
                .items
                .insert(b.index, Item::Waypoint { at, lift_m: 0.0 });
            report.inserted.push(b.index + 1);
            split_any = true;
        }
        if !split_any {
            for (i, p) in pts.iter().enumerate() {
                // Clearance first: a waypoint one leg needs higher is not
                // lowered for another's ceiling.
                let d = if lift[i] > 0.0 { lift[i] } else { -lower[i] };
                if d == 0.0 || !movable(i) {
                    continue;
                }
                if let Item::Waypoint { at, lift_m } | Item::LoiterTime { at, lift_m, .. } =
                    &mut mission.items[p.index]
                {
                    at.map.z += d;
                    if d > 0.0 {
                        *lift_m += d;
                        report.lifted.push((p.item, d));
                    } else {
                        report.lowered.push((p.item, -d));
                    }
                }
            }
        }
        // Keep the climb and descent limits (and the straight legs'
        // clearance) after the raises.
        let r = repair(mission, world, h_safe, vehicle);
        slopes.lifted.extend(r.lifted);
        slopes.unresolved = r.unresolved;
    }
    Ok((report, slopes))
}

/// Where the vehicle aims for one terrain-frame item: the item's height
/// above terrain on the vehicle's corrected terrain there (what
/// ArduCopter reports as the target's altitude, POSITION_TARGET_GLOBAL_INT,
/// while flying to it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TerrainTarget {
    /// Mission item number (1-based, as ground stations show it).
    pub item: usize,
    /// Degrees.
    pub lat: f64,
    /// Degrees.
    pub lon: f64,
    /// The item's height above terrain, metres.
    pub alt_terrain: f64,
    /// The vehicle's terrain AMSL there before the reference offset, metres.
    pub vehicle_terrain: f64,
    /// The reference offset, metres.
    pub offset: f64,
    /// The target AMSL: vehicle terrain + offset + height above terrain.
    pub target_amsl: f64,
    /// The exact ground AMSL there, metres.
    pub ground_amsl: f64,
}

/// The targets of every positioned terrain-frame item of `raw`, over the
/// vehicle's grid of `ground`'s heights every `spacing` metres placed by
/// `placement`, for a vehicle armed at `anchor`'s home.
pub fn terrain_targets(
    raw: &crate::mission::raw::RawMission,
    ground: &Ground,
    anchor: &Anchor,
    spacing: u16,
    placement: Placement,
) -> Result<Vec<TerrainTarget>, FlownError> {
    let heights = GroundHeights::new(ground, *anchor);
    let model = FlownTerrain::new(&heights, spacing, placement, anchor)?;
    let mut out = Vec::new();
    for (i, it) in raw.items.iter().enumerate() {
        if !is_terrain_frame(it.frame) || (it.lat == 0.0 && it.lon == 0.0) {
            continue;
        }
        let vehicle_terrain = model.vehicle().height_amsl(it.lat, it.lon)?;
        let ground_amsl = heights
            .height_amsl(it.lat, it.lon)
            .ok_or(FlownError::NoGround {
                lat: it.lat,
                lon: it.lon,
            })?;
        let alt_terrain = f64::from(it.alt);
        out.push(TerrainTarget {
            item: i + 1,
            lat: it.lat,
            lon: it.lon,
            alt_terrain,
            vehicle_terrain,
            offset: model.offset(),
            target_amsl: vehicle_terrain + model.offset() + alt_terrain,
            ground_amsl,
        });
    }
    Ok(out)
}

/// Whether a raw item's frame is ArduPilot's terrain frame
/// (MAV_FRAME_GLOBAL_TERRAIN_ALT, or its _INT twin).
pub fn is_terrain_frame(frame: u8) -> bool {
    matches!(frame, 10 | 11)
}

/// The terrain-frame legs of `raw` (read into `mission` over `ground`)
/// as ArduPilot flies them, each as its sampled points from start to end
/// (map metres), over the vehicle's grid every `spacing` metres placed by
/// `placement`. Empty when the mission is not an ArduPilot one or has no
/// terrain-frame item.
pub fn flown_polylines(
    mission: &Mission,
    raw: &crate::mission::raw::RawMission,
    ground: &Ground,
    spacing: u16,
    placement: Placement,
) -> Result<Vec<Vec<MapPoint>>, FlownError> {
    if raw.firmware != crate::mission::raw::Firmware::ArduPilot
        || raw.items.len() != mission.items.len()
        || !raw.items.iter().any(|i| is_terrain_frame(i.frame))
    {
        return Ok(Vec::new());
    }
    let heights = GroundHeights::new(ground, mission.anchor);
    let model = FlownTerrain::new(&heights, spacing, placement, &mission.anchor)?;
    let terrain = |i: usize| is_terrain_frame(raw.items[i].frame);
    let legs = flown_legs(mission, ground, &model, &terrain)?;
    let pts = flight_points(mission);
    Ok(legs
        .iter()
        .map(|l| {
            let (za, zb) = (pts[l.leg].at.z, pts[l.leg + 1].at.z);
            l.samples.iter().map(|s| l.point_at(s, za, zb)).collect()
        })
        .collect())
}
