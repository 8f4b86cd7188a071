//! Seeded composite objects with exact part labels, for tests and benchmarks of segmentation.
//!
//! Each [`Family`] builds an object from solid primitives ([`shapes::Solid`]), each primitive
//! belonging to one named part (handles, heads, tips, caps, bases, rims, loops, jaws around a
//! pivot, branches), with proportions, bends and part sizes drawn from a seeded stream. The
//! surface of the union is sampled (area-weighted; points inside another primitive are dropped),
//! so every point carries the part of the primitive it lies on: the labels are exact by
//! construction. The object is then turned to a random orientation and moved, and optionally
//! given Gaussian noise, so that nothing downstream can rely on the axes it was built in.

pub mod shapes;

use crate::Object;
use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;
use shapes::Solid;

/// A family of generated objects: what parts it has and how they are put together.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Family {
    /// A straight or bent handle with a crosswise head at one end (hammer, mallet, axe).
    Hammer,
    /// A thick handle, a thin shaft and a short tapered tip (screwdriver, awl).
    Screwdriver,
    /// A round or box-shaped body with a small cap on top (bottle).
    Bottle,
    /// An open cup with a loop handle on its side; the top band of its wall is the rim (mug).
    Mug,
    /// A handle and a long flat blade (knife, spatula).
    Knife,
    /// Two handles and two jaws around a pivot (pliers, spring clamp).
    Pliers,
    /// A wide flat disc or dome with a knob on top (pot lid).
    Lid,
    /// A body with a sprayer head on top and a nozzle branching sideways (spray bottle).
    SprayBottle,
}

impl Family {
    /// Every family.
    pub const ALL: [Self; 8] = [
        Self::Hammer,
        Self::Screwdriver,
        Self::Bottle,
        Self::Mug,
        Self::Knife,
        Self::Pliers,
        Self::Lid,
        Self::SprayBottle,
    ];

    /// The category word the object is named by (what a user would call it).
    pub fn category(self) -> &'static str {
        match self {
            Self::Hammer => "hammer",
            Self::Screwdriver => "screwdriver",
            Self::Bottle => "bottle",
            Self::Mug => "mug",
            Self::Knife => "knife",
            Self::Pliers => "pliers",
            Self::Lid => "lid",
            Self::SprayBottle => "spray bottle",
        }
    }

    /// The family's part names, in the order of the part indices of [`Generated::point_part`].
    pub fn parts(self) -> &'static [&'static str] {
        match self {
            Self::Hammer => &["handle", "head"],
            Self::Screwdriver => &["handle", "shaft", "tip"],
            Self::Bottle => &["body", "cap"],
            Self::Mug => &["body", "handle", "rim"],
            Self::Knife => &["handle", "blade"],
            Self::Pliers => &["handle", "jaws"],
            Self::Lid => &["rim", "handle"],
            Self::SprayBottle => &["body", "sprayer"],
        }
    }
}

/// Options of the generator.
#[derive(Clone, Debug, PartialEq)]
pub struct GenerateOptions {
    /// Points per object.
    pub num_points: usize,
    /// Standard deviation of the Gaussian noise added to every coordinate (m); the normals are
    /// the exact ones.
    pub noise_m: f32,
}

impl Default for GenerateOptions {
    fn default() -> Self {
        Self {
            num_points: 20_000,
            noise_m: 0.0,
        }
    }
}

/// A generated object and its exact part labels.
#[derive(Clone, Debug)]
pub struct Generated {
    /// The family it was drawn from.
    pub family: Family,
    /// The seed it was drawn with.
    pub seed: u64,
    /// The object, named by its family's category word, in a random pose (no mesh).
    pub object: Object,
    /// The part names (the family's).
    pub parts: Vec<String>,
    /// The part of each point (an index into `parts`): every point has exactly one.
    pub point_part: Vec<usize>,
}

/// One primitive of an object under construction and the part it belongs to.
struct Piece {
    solid: Solid,
    part: usize,
    /// Points of this piece nearer than the radius to the line (point, unit direction) are
    /// dropped: a handle cut off where it enters a thinner wall.
    cut_inside: Option<(Point3<f32>, Vector3<f32>, f32)>,
}

impl Piece {
    /// A piece of part `part` that is not cut.
    fn new(solid: Solid, part: usize) -> Self {
        Self {
            solid,
            part,
            cut_inside: None,
        }
    }
}

/// Uniform in `[lo, hi)`.
fn range(rng: &mut ChaCha8Rng, lo: f32, hi: f32) -> f32 {
    lo + (hi - lo) * rng.random::<f32>()
}

/// A tube along the polyline `path` (radius from `r0` to `r1` along it), as frusta joined by
/// spheres, all of part `part`.
fn tube(path: &[Point3<f32>], r0: f32, r1: f32, part: usize, out: &mut Vec<Piece>) {
    let k = path.len().saturating_sub(1).max(1) as f32;
    for (i, w) in path.windows(2).enumerate() {
        let (ra, rb) = (
            r0 + (r1 - r0) * i as f32 / k,
            r0 + (r1 - r0) * (i + 1) as f32 / k,
        );
        out.push(Piece::new(
            Solid::Frustum {
                a: w[0],
                b: w[1],
                ra,
                rb,
            },
            part,
        ));
        if i + 2 < path.len() {
            out.push(Piece::new(
                Solid::Sphere {
                    centre: w[1],
                    radius: rb,
                },
                part,
            ));
        }
    }
}

/// Points of an arc of `length` from the origin along +x, bent in the x-y plane by the total
/// angle `bend` (radians), in `steps` pieces.
fn bent_path(length: f32, bend: f32, steps: usize) -> Vec<Point3<f32>> {
    let mut p = Point3::origin();
    let mut out = vec![p];
    let step = length / steps as f32;
    for i in 0..steps {
        let heading = bend * (i as f32 + 0.5) / steps as f32;
        p += Vector3::new(heading.cos(), heading.sin(), 0.0) * step;
        out.push(p);
    }
    out
}

/// An axis-aligned box as a prism (half extents `h`, centred at `c`).
fn cuboid(c: Point3<f32>, h: [f32; 3]) -> Solid {
    Solid::Prism {
        polygon: vec![[-h[0], -h[1]], [h[0], -h[1]], [h[0], h[1]], [-h[0], h[1]]],
        thickness: 2.0 * h[2],
        rotation: UnitQuaternion::identity(),
        origin: c,
    }
}

/// The primitives of one object of `family`.
fn build(family: Family, rng: &mut ChaCha8Rng) -> Vec<Piece> {
    let mut out = Vec::new();
    match family {
        Family::Hammer => {
            let length = range(rng, 0.2, 0.33);
            let r = range(rng, 0.011, 0.017);
            let bend = range(rng, -0.25, 0.25);
            let path = bent_path(length, bend, 8);
            let end = *path.last().unwrap_or(&Point3::origin());
            tube(&path, r, r * range(rng, 0.75, 1.0), 0, &mut out);
            let heading = bend;
            let along = Vector3::new(heading.cos(), heading.sin(), 0.0);
            let across = Vector3::new(-heading.sin(), heading.cos(), 0.0);
            let head_half = range(rng, 0.045, 0.075);
            let section = range(rng, 0.012, 0.018);
            let offset = range(rng, -0.3, 0.3) * head_half;
            let centre = end + along * section * 0.8 + across * offset;
            let rotation = UnitQuaternion::rotation_between(&Vector3::x(), &across)
                .unwrap_or_else(UnitQuaternion::identity);
            out.push(Piece::new(
                Solid::Prism {
                    polygon: vec![
                        [-head_half, -section],
                        [head_half, -section],
                        [head_half, section],
                        [-head_half, section],
                    ],
                    thickness: 2.0 * section,
                    rotation,
                    origin: centre,
                },
                1,
            ));
        }
        Family::Screwdriver => {
            let handle = range(rng, 0.085, 0.125);
            let rh = range(rng, 0.012, 0.019);
            let shaft = range(rng, 0.07, 0.16);
            let rs = range(rng, 0.0025, 0.004);
            let tip = range(rng, 0.008, 0.013);
            tube(
                &[Point3::origin(), Point3::new(handle, 0.0, 0.0)],
                rh * range(rng, 0.85, 1.0),
                rh,
                0,
                &mut out,
            );
            out.push(Piece::new(
                Solid::Frustum {
                    a: Point3::new(handle - 0.002, 0.0, 0.0),
                    b: Point3::new(handle + shaft, 0.0, 0.0),
                    ra: rs,
                    rb: rs,
                },
                1,
            ));
            out.push(Piece::new(
                Solid::Frustum {
                    a: Point3::new(handle + shaft, 0.0, 0.0),
                    b: Point3::new(handle + shaft + tip, 0.0, 0.0),
                    ra: rs,
                    rb: rs * range(rng, 0.15, 0.35),
                },
                2,
            ));
        }
        Family::Bottle => {
            let height = range(rng, 0.14, 0.25);
            let r = range(rng, 0.028, 0.045);
            let cap_r = r * range(rng, 0.3, 0.55);
            let cap_h = range(rng, 0.015, 0.035);
            if rng.random::<bool>() {
                tube(
                    &[Point3::origin(), Point3::new(0.0, 0.0, height)],
                    r,
                    r,
                    0,
                    &mut out,
                );
            } else {
                let depth = r * range(rng, 0.5, 0.9);
                out.push(Piece::new(
                    cuboid(
                        Point3::new(0.0, 0.0, 0.5 * height),
                        [r, depth, 0.5 * height],
                    ),
                    0,
                ));
            }
            out.push(Piece::new(
                Solid::Frustum {
                    a: Point3::new(0.0, 0.0, height - 0.002),
                    b: Point3::new(0.0, 0.0, height + cap_h),
                    ra: cap_r,
                    rb: cap_r,
                },
                1,
            ));
        }
        Family::Mug => {
            let outer = range(rng, 0.035, 0.05);
            let height = range(rng, 0.075, 0.11);
            let wall = range(rng, 0.003, 0.005);
            out.push(Piece::new(
                Solid::Cup {
                    base: Point3::origin(),
                    axis: Vector3::z(),
                    outer,
                    wall,
                    height,
                },
                0,
            ));
            let ring = range(rng, 0.022, 0.032).min(0.4 * height);
            let tube_r = range(rng, 0.005, 0.008);
            // The ring's ends run into the wall and are cut at its middle, so the tube, thicker
            // than the wall, never shows inside the cup.
            let centre = Point3::new(outer + 0.1 * ring, 0.0, 0.5 * height);
            out.push(Piece {
                solid: Solid::TorusArc {
                    centre,
                    u: Vector3::x(),
                    v: Vector3::z(),
                    ring,
                    tube: tube_r,
                    from: -2.0,
                    to: 2.0,
                },
                part: 1,
                cut_inside: Some((Point3::origin(), Vector3::z(), outer - 0.5 * wall)),
            });
        }
        Family::Knife => {
            let handle = range(rng, 0.09, 0.13);
            let hw = range(rng, 0.008, 0.012);
            let ht = range(rng, 0.006, 0.009);
            out.push(Piece::new(
                cuboid(Point3::new(0.5 * handle, 0.0, 0.0), [0.5 * handle, hw, ht]),
                0,
            ));
            let blade = range(rng, 0.11, 0.2);
            let bw = range(rng, 0.016, 0.035);
            let bt = range(rng, 0.0015, 0.0025);
            let pointed = range(rng, 0.2, 0.6) * blade;
            let x0 = handle - 0.002;
            out.push(Piece::new(
                Solid::Prism {
                    polygon: vec![
                        [x0, -bw * 0.5],
                        [x0 + blade - pointed, -bw * 0.5],
                        [x0 + blade, bw * 0.35],
                        [x0 + blade - 0.3 * pointed, bw * 0.5],
                        [x0, bw * 0.5],
                    ],
                    thickness: bt,
                    rotation: UnitQuaternion::identity(),
                    origin: Point3::origin(),
                },
                1,
            ));
        }
        Family::Pliers => {
            let handle = range(rng, 0.09, 0.15);
            let spread = range(rng, 0.12, 0.28);
            let r = range(rng, 0.005, 0.008);
            let thick = range(rng, 0.008, 0.012);
            for side in [-1.0f32, 1.0] {
                let dir = Vector3::new(-spread.cos(), side * spread.sin(), 0.0);
                let bend = range(rng, -0.15, 0.15);
                let path: Vec<Point3<f32>> = bent_path(handle, side * bend, 6)
                    .into_iter()
                    .map(|p| {
                        let rotation = UnitQuaternion::rotation_between(&Vector3::x(), &dir)
                            .unwrap_or_else(UnitQuaternion::identity);
                        Point3::from(rotation * p.coords)
                    })
                    .collect();
                tube(&path, r * 1.1, r, 0, &mut out);
            }
            let jaw = range(rng, 0.03, 0.06);
            let jaw_w = range(rng, 0.006, 0.01);
            for side in [-1.0f32, 1.0] {
                out.push(Piece::new(
                    Solid::Prism {
                        polygon: vec![
                            [0.0, side.min(0.0) * jaw_w],
                            [jaw, side.min(0.0) * jaw_w * 0.5],
                            [jaw, side.max(0.0) * jaw_w * 0.5],
                            [0.0, side.max(0.0) * jaw_w],
                        ],
                        thickness: thick,
                        rotation: UnitQuaternion::identity(),
                        origin: Point3::new(0.0, side * 0.0015, 0.0),
                    },
                    1,
                ));
            }
            out.push(Piece::new(
                Solid::Frustum {
                    a: Point3::new(0.0, 0.0, -0.5 * thick - 0.001),
                    b: Point3::new(0.0, 0.0, 0.5 * thick + 0.001),
                    ra: jaw_w * 1.1,
                    rb: jaw_w * 1.1,
                },
                1,
            ));
        }
        Family::Lid => {
            let r = range(rng, 0.08, 0.13);
            let t = range(rng, 0.004, 0.008);
            out.push(Piece::new(
                Solid::Frustum {
                    a: Point3::origin(),
                    b: Point3::new(0.0, 0.0, t),
                    ra: r,
                    rb: r * range(rng, 0.85, 1.0),
                },
                0,
            ));
            let knob_h = range(rng, 0.018, 0.035);
            if rng.random::<bool>() {
                let kr = range(rng, 0.01, 0.02);
                tube(
                    &[
                        Point3::new(0.0, 0.0, t - 0.001),
                        Point3::new(0.0, 0.0, t + knob_h),
                    ],
                    kr * 0.7,
                    kr,
                    1,
                    &mut out,
                );
            } else {
                let half_len = range(rng, 0.025, 0.045);
                out.push(Piece::new(
                    cuboid(
                        Point3::new(0.0, 0.0, t + 0.5 * knob_h - 0.001),
                        [half_len, range(rng, 0.006, 0.01), 0.5 * knob_h],
                    ),
                    1,
                ));
            }
        }
        Family::SprayBottle => {
            let height = range(rng, 0.15, 0.24);
            let r = range(rng, 0.03, 0.045);
            tube(
                &[Point3::origin(), Point3::new(0.0, 0.0, height)],
                r,
                r * range(rng, 0.8, 1.0),
                0,
                &mut out,
            );
            let head_h = range(rng, 0.04, 0.06);
            let head_w = range(rng, 0.012, 0.02);
            out.push(Piece::new(
                cuboid(
                    Point3::new(0.0, 0.0, height + 0.5 * head_h - 0.002),
                    [head_w * 1.3, head_w, 0.5 * head_h],
                ),
                1,
            ));
            let nozzle = range(rng, 0.03, 0.05);
            out.push(Piece::new(
                Solid::Frustum {
                    a: Point3::new(0.0, 0.0, height + 0.8 * head_h),
                    b: Point3::new(nozzle + head_w, 0.0, height + 0.8 * head_h),
                    ra: 0.008,
                    rb: 0.006,
                },
                1,
            ));
        }
    }
    out
}

/// Draws one object of `family` from `seed` (the same family, seed and options give the same
/// object, points and labels).
pub fn generate(family: Family, seed: u64, options: &GenerateOptions) -> Generated {
    let mut rng =
        ChaCha8Rng::seed_from_u64(seed ^ (family as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let pieces = build(family, &mut rng);
    let areas: Vec<f32> = pieces.iter().map(|p| p.solid.area()).collect();
    let total: f32 = areas.iter().sum();
    let n = options.num_points.max(1);
    let mut points = Vec::with_capacity(n);
    let mut normals = Vec::with_capacity(n);
    let mut point_part = Vec::with_capacity(n);
    // Points inside another solid by more than this are not on the union's surface.
    let margin = 1e-5;
    let rim_band = range(&mut rng, 0.1, 0.14);
    let mut attempts = 0usize;
    while points.len() < n && attempts < 50 * n {
        attempts += 1;
        let mut pick = rng.random::<f32>() * total;
        let mut k = 0;
        while k + 1 < areas.len() && pick > areas[k] {
            pick -= areas[k];
            k += 1;
        }
        let (p, normal) = pieces[k].solid.sample(&mut rng);
        if let Some((origin, axis, radius)) = pieces[k].cut_inside {
            let d = p - origin;
            if (d - axis * d.dot(&axis)).norm() < radius {
                continue;
            }
        }
        if pieces
            .iter()
            .enumerate()
            .any(|(j, other)| j != k && other.solid.contains(&p, margin))
        {
            continue;
        }
        let mut part = pieces[k].part;
        if family == Family::Mug
            && pieces[k]
                .solid
                .cup_height_fraction(&p)
                .is_some_and(|h| h > 1.0 - rim_band)
        {
            part = 2;
        }
        points.push(p);
        normals.push(normal);
        point_part.push(part);
    }
    // A random pose: nothing may depend on the frame the object was built in.
    let rotation = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        rng.random::<f32>() - 0.5,
        rng.random::<f32>() - 0.5,
        rng.random::<f32>() - 0.5,
        rng.random::<f32>() - 0.5,
    ));
    let translation = Translation3::new(
        range(&mut rng, -0.2, 0.2),
        range(&mut rng, -0.2, 0.2),
        range(&mut rng, 0.0, 0.3),
    );
    let noise = rand_distr::Normal::new(0.0f32, options.noise_m.max(0.0)).ok();
    for (p, nv) in points.iter_mut().zip(normals.iter_mut()) {
        let mut q = translation * (rotation * *p);
        if let Some(noise) = noise.filter(|_| options.noise_m > 0.0) {
            use rand_distr::Distribution as _;
            q += Vector3::new(
                noise.sample(&mut rng),
                noise.sample(&mut rng),
                noise.sample(&mut rng),
            );
        }
        *p = q;
        *nv = rotation * *nv;
    }
    Generated {
        family,
        seed,
        object: Object {
            name: family.category().to_owned(),
            source: None,
            points,
            normals,
            mesh: None,
            mass_kg: None,
        },
        parts: family.parts().iter().map(|s| (*s).to_owned()).collect(),
        point_part,
    }
}

/// `per_family` objects of every family (seeds `0..per_family`), e.g. 25 per family for 200.
pub fn generate_set(per_family: u64, options: &GenerateOptions) -> Vec<Generated> {
    Family::ALL
        .iter()
        .flat_map(|&f| (0..per_family).map(move |s| (f, s)))
        .map(|(f, s)| generate(f, s, options))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_point_has_one_part_and_every_part_has_points() {
        for g in generate_set(
            3,
            &GenerateOptions {
                num_points: 3000,
                noise_m: 0.0,
            },
        ) {
            assert_eq!(g.object.points.len(), 3000, "{:?} {}", g.family, g.seed);
            assert_eq!(g.point_part.len(), g.object.points.len());
            assert_eq!(g.object.normals.len(), g.object.points.len());
            let mut counts = vec![0usize; g.parts.len()];
            for &p in &g.point_part {
                counts[p] += 1;
            }
            assert!(
                counts.iter().all(|&c| c > 0),
                "{:?} {}: {counts:?}",
                g.family,
                g.seed
            );
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_object() {
        let o = GenerateOptions {
            num_points: 500,
            noise_m: 0.0005,
        };
        let (a, b) = (
            generate(Family::Pliers, 4, &o),
            generate(Family::Pliers, 4, &o),
        );
        assert_eq!(a.object.points, b.object.points);
        assert_eq!(a.point_part, b.point_part);
    }
}
