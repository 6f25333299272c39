//! The ground a plan is judged over, whatever its source: the paper's
//! Gaussian terrain (generated from a seed or listed peak by peak), or a
//! DEM in the map frame with the obstacles of an obstacle file.
//!
//! The optimizer always reads a [`super::Grid`] built from the source; the
//! mission pipeline, `dhole check` and the metrics read this type, which
//! gives the exact surface (Eq. 1 summed, or the DEM interpolated at each
//! point's own latitude and longitude).

use super::dem::ground::DemGround;
use super::obstacles::{Footprint, Obstacle, Top};
use super::{Cylinder, Surface, Terrain};

/// The ground under a map, with its obstacles.
#[derive(Debug, Clone)]
pub enum Ground {
    /// Eq. 1: Gaussian peaks, each an obstacle cylinder.
    Peaks(Terrain),
    /// A DEM with data obstacles.
    Dem(Box<DemWorld>),
}

/// A DEM in the map frame and the obstacles standing on it.
#[derive(Debug, Clone)]
pub struct DemWorld {
    /// The DEM in the map frame.
    pub ground: DemGround,
    /// Obstacles from the obstacle file, in the map frame.
    pub obstacles: Vec<Obstacle>,
    /// The flat-topped discs among `obstacles`, as cylinders (judged by
    /// the cylinder rules, which are exact for them).
    cylinders: Vec<Cylinder>,
    /// The other obstacles: polygons and no-fly zones (judged leg by leg
    /// by [`super::obstacles::leg_clearance`]).
    shapes: Vec<Obstacle>,
}

impl DemWorld {
    /// A DEM world with its obstacles.
    pub fn new(ground: DemGround, obstacles: Vec<Obstacle>) -> DemWorld {
        let mut cylinders = Vec::new();
        let mut shapes = Vec::new();
        for o in &obstacles {
            match (&o.footprint, o.top) {
                (Footprint::Circle { centre, radius }, Top::At(top)) => cylinders.push(Cylinder {
                    x: centre[0],
                    y: centre[1],
                    radius: *radius,
                    height: top,
                }),
                _ => shapes.push(o.clone()),
            }
        }
        DemWorld {
            ground,
            obstacles,
            cylinders,
            shapes,
        }
    }

    /// Every obstacle as a cylinder the planner's fitness penalises: the
    /// disc around a polygon's corners, and for a no-fly zone a top
    /// `above` metres over the highest ground of the map, which no path
    /// in the search bounds can clear.
    pub(crate) fn fitness_cylinders(&self, above: f64) -> Vec<Cylinder> {
        self.obstacles
            .iter()
            .map(|o| {
                let (c, r) = match &o.footprint {
                    Footprint::Circle { centre, radius } => (*centre, *radius),
                    Footprint::Polygon(v) => {
                        let n = v.len() as f64;
                        let c = v
                            .iter()
                            .fold([0.0, 0.0], |s, p| [s[0] + p[0] / n, s[1] + p[1] / n]);
                        let r = v
                            .iter()
                            .map(|p| (p[0] - c[0]).hypot(p[1] - c[1]))
                            .fold(0.0, f64::max);
                        (c, r)
                    }
                };
                Cylinder {
                    x: c[0],
                    y: c[1],
                    radius: r,
                    height: match o.top {
                        Top::At(t) => t,
                        Top::NoFly => above,
                    },
                }
            })
            .collect()
    }
}

impl Ground {
    /// Level ground at the map datum (height 0) over a map of `size`
    /// metres, without obstacles: what stands in for a ground that could
    /// not be read, where a caller shows that it is missing.
    pub fn flat(size: [f64; 2]) -> Ground {
        Ground::Peaks(Terrain::from_peaks(size, Vec::new()))
    }

    /// The analytic terrain (Eq. 1) behind this ground, for what is
    /// defined on the peaks themselves (the paper's fitness); None over a
    /// DEM.
    pub fn peaks(&self) -> Option<&Terrain> {
        match self {
            Ground::Peaks(t) => Some(t),
            Ground::Dem(_) => None,
        }
    }

    /// Map extent [x, y], metres.
    pub fn size(&self) -> [f64; 2] {
        match self {
            Ground::Peaks(t) => t.size(),
            Ground::Dem(d) => d.ground.size(),
        }
    }

    /// The obstacle cylinders the check judges sample by sample.
    pub fn cylinders(&self) -> &[Cylinder] {
        match self {
            Ground::Peaks(t) => t.obstacles(),
            Ground::Dem(d) => &d.cylinders,
        }
    }

    /// The flat-topped polygons among [`Ground::shapes`] as the cylinders
    /// around them (what the mission repair lifts over; no-fly zones
    /// cannot be lifted over and are left out).
    pub(crate) fn shape_cylinders(&self) -> Vec<Cylinder> {
        match self {
            Ground::Peaks(_) => Vec::new(),
            Ground::Dem(d) => d
                .fitness_cylinders(0.0)
                .into_iter()
                .zip(&d.obstacles)
                .filter(|(_, o)| {
                    matches!(o.footprint, Footprint::Polygon(_)) && matches!(o.top, Top::At(_))
                })
                .map(|(c, _)| c)
                .collect(),
        }
    }

    /// The obstacles the check judges leg by leg, exactly (polygons and
    /// no-fly zones; none for the paper's terrain).
    pub fn shapes(&self) -> &[Obstacle] {
        match self {
            Ground::Peaks(_) => &[],
            Ground::Dem(d) => &d.shapes,
        }
    }
}

impl Surface for Ground {
    fn height(&self, x: f64, y: f64) -> f64 {
        match self {
            Ground::Peaks(t) => t.height(x, y),
            Ground::Dem(d) => d.ground.height(x, y),
        }
    }
}
