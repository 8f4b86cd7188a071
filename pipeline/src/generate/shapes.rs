//! Solid primitives the generated objects are made of: each can be sampled on its surface
//! (area-weighted, with outward normals) and tested for containment, so that a union of
//! primitives is sampled as its outer surface only (points inside another primitive are dropped).

use nalgebra::{Point3, UnitQuaternion, Vector3};
use rand::Rng as _;
use rand_chacha::ChaCha8Rng;
use std::f32::consts::TAU;

/// A solid primitive, in the object's frame (metres).
#[derive(Clone, Debug)]
pub enum Solid {
    /// A frustum from `a` (radius `ra`) to `b` (radius `rb`), closed by flat discs.
    Frustum {
        /// One end's centre.
        a: Point3<f32>,
        /// The other end's centre.
        b: Point3<f32>,
        /// Radius at `a`.
        ra: f32,
        /// Radius at `b`.
        rb: f32,
    },
    /// A sphere (closes the joints of a bent tube).
    Sphere {
        /// Centre.
        centre: Point3<f32>,
        /// Radius.
        radius: f32,
    },
    /// A convex polyhedron: a planar convex polygon (counter-clockwise in its own x-y plane)
    /// extruded by `thickness` along its own z, placed by `rotation` and `origin`.
    Prism {
        /// The polygon's corners in its plane (m).
        polygon: Vec<[f32; 2]>,
        /// Extrusion along the plane's normal, centred on the plane (m).
        thickness: f32,
        /// Object-from-prism rotation.
        rotation: UnitQuaternion<f32>,
        /// The prism's origin in the object frame.
        origin: Point3<f32>,
    },
    /// A tube bent around a circle: centre `centre`, ring radius `ring`, tube radius `tube`, in
    /// the plane spanned by `u` and `v` (unit, orthogonal), from angle `from` to `to` (radians,
    /// measured from `u` towards `v`); the ends are open (they end inside other solids) unless
    /// the arc is a full turn.
    TorusArc {
        /// Centre of the ring.
        centre: Point3<f32>,
        /// First in-plane direction.
        u: Vector3<f32>,
        /// Second in-plane direction.
        v: Vector3<f32>,
        /// Ring radius.
        ring: f32,
        /// Tube radius.
        tube: f32,
        /// Start angle.
        from: f32,
        /// End angle.
        to: f32,
    },
    /// An open cup: a cylindrical wall about `axis` from `base` up `height`, outer radius `outer`,
    /// wall `wall` thick, with a floor `wall` thick; open at the top.
    Cup {
        /// Centre of the outside of the floor.
        base: Point3<f32>,
        /// Unit axis, base to opening.
        axis: Vector3<f32>,
        /// Outer radius.
        outer: f32,
        /// Wall and floor thickness.
        wall: f32,
        /// Height.
        height: f32,
    },
}

/// A point on a solid's surface with its outward unit normal.
pub type SurfacePoint = (Point3<f32>, Vector3<f32>);

/// Two unit vectors orthogonal to `axis` and to each other.
fn basis(axis: &Vector3<f32>) -> (Vector3<f32>, Vector3<f32>) {
    let helper = if axis.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = axis.cross(&helper).normalize();
    (u, axis.cross(&u))
}

/// A uniform point in the disc of radius `r` (as its two plane coordinates).
fn in_disc(rng: &mut ChaCha8Rng, r: f32) -> (f32, f32) {
    let (rr, a) = (r * rng.random::<f32>().sqrt(), TAU * rng.random::<f32>());
    (rr * a.cos(), rr * a.sin())
}

impl Solid {
    /// Surface area (m^2).
    pub fn area(&self) -> f32 {
        match self {
            Self::Frustum { a, b, ra, rb } => {
                let l = (b - a).norm();
                let slant = l.hypot(ra - rb);
                std::f32::consts::PI * ((ra + rb) * slant + ra * ra + rb * rb)
            }
            Self::Sphere { radius, .. } => 2.0 * TAU * radius * radius,
            Self::Prism {
                polygon, thickness, ..
            } => {
                let (area, perimeter) = polygon_area_perimeter(polygon);
                2.0 * area + perimeter * thickness
            }
            Self::TorusArc {
                ring,
                tube,
                from,
                to,
                ..
            } => (to - from).abs() * ring * TAU * tube,
            Self::Cup {
                outer,
                wall,
                height,
                ..
            } => {
                let inner = outer - wall;
                let pi = std::f32::consts::PI;
                TAU * outer * height
                    + TAU * inner * (height - wall)
                    + pi * outer * outer
                    + pi * inner * inner
                    + pi * (outer * outer - inner * inner)
            }
        }
    }

    /// A point drawn uniformly (by area) on the surface.
    pub fn sample(&self, rng: &mut ChaCha8Rng) -> SurfacePoint {
        match self {
            Self::Frustum { a, b, ra, rb } => {
                let axis_v = b - a;
                let l = axis_v.norm().max(1e-9);
                let axis = axis_v / l;
                let (u, v) = basis(&axis);
                let slant = l.hypot(ra - rb);
                let pi = std::f32::consts::PI;
                let side = pi * (ra + rb) * slant;
                let total = side + pi * (ra * ra + rb * rb);
                let pick = rng.random::<f32>() * total;
                if pick < side {
                    // t with density proportional to the radius at t.
                    let t = loop {
                        let t = rng.random::<f32>();
                        let r = ra + (rb - ra) * t;
                        if rng.random::<f32>() * ra.max(*rb) <= r {
                            break t;
                        }
                    };
                    let r = ra + (rb - ra) * t;
                    let ang = TAU * rng.random::<f32>();
                    let radial = u * ang.cos() + v * ang.sin();
                    let p = a + axis_v * t + radial * r;
                    let n = (radial * l + axis * (ra - rb)).normalize();
                    (p, n)
                } else if pick < side + pi * ra * ra {
                    let (x, y) = in_disc(rng, *ra);
                    (a + u * x + v * y, -axis)
                } else {
                    let (x, y) = in_disc(rng, *rb);
                    (b + u * x + v * y, axis)
                }
            }
            Self::Sphere { centre, radius } => {
                let d = random_direction(rng);
                (centre + d * *radius, d)
            }
            Self::Prism {
                polygon,
                thickness,
                rotation,
                origin,
            } => {
                let (area, perimeter) = polygon_area_perimeter(polygon);
                let caps = 2.0 * area;
                let total = caps + perimeter * thickness;
                let pick = rng.random::<f32>() * total;
                let half = 0.5 * thickness;
                let (local, normal) = if pick < caps {
                    let (x, y) = in_polygon(rng, polygon);
                    if pick < area {
                        (Vector3::new(x, y, half), Vector3::z())
                    } else {
                        (Vector3::new(x, y, -half), -Vector3::z())
                    }
                } else {
                    let mut s = rng.random::<f32>() * perimeter;
                    let k = polygon.len();
                    let mut out = (Vector3::zeros(), Vector3::x());
                    for i in 0..k {
                        let (p, q) = (polygon[i], polygon[(i + 1) % k]);
                        let len = (q[0] - p[0]).hypot(q[1] - p[1]);
                        if s <= len || i + 1 == k {
                            let t = (s / len.max(1e-9)).clamp(0.0, 1.0);
                            let z = (rng.random::<f32>() - 0.5) * thickness;
                            let x = p[0] + (q[0] - p[0]) * t;
                            let y = p[1] + (q[1] - p[1]) * t;
                            let n = Vector3::new(q[1] - p[1], p[0] - q[0], 0.0) / len.max(1e-9);
                            out = (Vector3::new(x, y, z), n);
                            break;
                        }
                        s -= len;
                    }
                    out
                };
                (origin + rotation * local, rotation * normal)
            }
            Self::TorusArc {
                centre,
                u,
                v,
                ring,
                tube,
                from,
                to,
            } => {
                let w = u.cross(v);
                loop {
                    let theta = from + (to - from) * rng.random::<f32>();
                    let phi = TAU * rng.random::<f32>();
                    // Area element (ring + tube cos phi): rejection against its largest value.
                    let weight = (ring + tube * phi.cos()) / (ring + tube);
                    if rng.random::<f32>() > weight {
                        continue;
                    }
                    let radial = u * theta.cos() + v * theta.sin();
                    let n = radial * phi.cos() + w * phi.sin();
                    return (centre + radial * *ring + n * *tube, n);
                }
            }
            Self::Cup {
                base,
                axis,
                outer,
                wall,
                height,
            } => {
                let (u, v) = basis(axis);
                let inner = outer - wall;
                let pi = std::f32::consts::PI;
                let parts = [
                    TAU * outer * height,
                    TAU * inner * (height - wall),
                    pi * outer * outer,
                    pi * inner * inner,
                    pi * (outer * outer - inner * inner),
                ];
                let mut pick = rng.random::<f32>() * parts.iter().sum::<f32>();
                let mut which = 0;
                while which + 1 < parts.len() && pick > parts[which] {
                    pick -= parts[which];
                    which += 1;
                }
                let ang = TAU * rng.random::<f32>();
                let radial = u * ang.cos() + v * ang.sin();
                match which {
                    0 => (
                        base + radial * *outer + axis * (height * rng.random::<f32>()),
                        radial,
                    ),
                    1 => (
                        base + radial * inner
                            + axis * (wall + (height - wall) * rng.random::<f32>()),
                        -radial,
                    ),
                    2 => {
                        let (x, y) = in_disc(rng, *outer);
                        (base + u * x + v * y, -axis)
                    }
                    3 => {
                        let (x, y) = in_disc(rng, inner);
                        (base + u * x + v * y + axis * *wall, *axis)
                    }
                    _ => {
                        let r = (inner * inner
                            + (outer * outer - inner * inner) * rng.random::<f32>())
                        .sqrt();
                        (base + radial * r + axis * *height, *axis)
                    }
                }
            }
        }
    }

    /// Whether `p` lies inside the solid by more than `margin` (m).
    pub fn contains(&self, p: &Point3<f32>, margin: f32) -> bool {
        match self {
            Self::Frustum { a, b, ra, rb } => {
                let axis_v = b - a;
                let l = axis_v.norm().max(1e-9);
                let axis = axis_v / l;
                let h = (p - a).dot(&axis);
                if h < margin || h > l - margin {
                    return false;
                }
                let r = ra + (rb - ra) * h / l;
                ((p - a) - axis * h).norm() < r - margin
            }
            Self::Sphere { centre, radius } => (p - centre).norm() < radius - margin,
            Self::Prism {
                polygon,
                thickness,
                rotation,
                origin,
            } => {
                let local = rotation.inverse() * (p - origin);
                if local.z.abs() > 0.5 * thickness - margin {
                    return false;
                }
                let k = polygon.len();
                (0..k).all(|i| {
                    let (a, b) = (polygon[i], polygon[(i + 1) % k]);
                    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
                    let len = ex.hypot(ey).max(1e-9);
                    // Inside a counter-clockwise polygon: left of every edge.
                    (ex * (local.y - a[1]) - ey * (local.x - a[0])) / len > margin
                })
            }
            Self::TorusArc {
                centre,
                u,
                v,
                ring,
                tube,
                from,
                to,
            } => {
                let d = p - centre;
                let w = u.cross(v);
                let (x, y) = (d.dot(u), d.dot(v));
                let mut theta = y.atan2(x);
                while theta < *from {
                    theta += TAU;
                }
                if theta > *to {
                    return false;
                }
                let rho = x.hypot(y) - ring;
                rho.hypot(d.dot(&w)) < tube - margin
            }
            Self::Cup {
                base,
                axis,
                outer,
                wall,
                height,
            } => {
                let d = p - base;
                let h = d.dot(axis);
                let r = (d - axis * h).norm();
                if h < margin || h > height - margin || r > outer - margin {
                    return false;
                }
                h < wall - margin || r > outer - wall + margin
            }
        }
    }

    /// The height of `p` along a cup's axis over the cup's height (0 at its base, 1 at its
    /// opening); `None` for other solids.
    pub fn cup_height_fraction(&self, p: &Point3<f32>) -> Option<f32> {
        match self {
            Self::Cup {
                base, axis, height, ..
            } => Some((p - base).dot(axis) / height),
            _ => None,
        }
    }
}

/// A uniformly distributed unit vector.
pub fn random_direction(rng: &mut ChaCha8Rng) -> Vector3<f32> {
    let z = 2.0 * rng.random::<f32>() - 1.0;
    let a = TAU * rng.random::<f32>();
    let s = (1.0 - z * z).max(0.0).sqrt();
    Vector3::new(s * a.cos(), s * a.sin(), z)
}

/// Area and perimeter of a simple polygon.
fn polygon_area_perimeter(polygon: &[[f32; 2]]) -> (f32, f32) {
    let k = polygon.len();
    let mut area = 0.0;
    let mut perimeter = 0.0;
    for i in 0..k {
        let (a, b) = (polygon[i], polygon[(i + 1) % k]);
        area += a[0] * b[1] - b[0] * a[1];
        perimeter += (b[0] - a[0]).hypot(b[1] - a[1]);
    }
    (0.5 * area.abs(), perimeter)
}

/// A uniform point inside a convex polygon (a fan triangle chosen by area).
fn in_polygon(rng: &mut ChaCha8Rng, polygon: &[[f32; 2]]) -> (f32, f32) {
    let o = polygon[0];
    let tri_area = |i: usize| {
        let (a, b) = (polygon[i], polygon[i + 1]);
        0.5 * ((a[0] - o[0]) * (b[1] - o[1]) - (b[0] - o[0]) * (a[1] - o[1])).abs()
    };
    let areas: Vec<f32> = (1..polygon.len() - 1).map(tri_area).collect();
    let mut pick = rng.random::<f32>() * areas.iter().sum::<f32>();
    let mut i = 0;
    while i + 1 < areas.len() && pick > areas[i] {
        pick -= areas[i];
        i += 1;
    }
    let (a, b) = (polygon[i + 1], polygon[i + 2]);
    let (mut s, mut t) = (rng.random::<f32>(), rng.random::<f32>());
    if s + t > 1.0 {
        s = 1.0 - s;
        t = 1.0 - t;
    }
    (
        o[0] + s * (a[0] - o[0]) + t * (b[0] - o[0]),
        o[1] + s * (a[1] - o[1]) + t * (b[1] - o[1]),
    )
}
