//! Distances between the primitive shapes of the collision model, m: closed forms for capsule–capsule,
//! capsule–plane and capsule–box (and, in the tests and the benchmark, parry3d-f64's capsule–capsule and
//! segment–cuboid as the independent references).
//!
//! A capsule is the set of points within `r` of a segment `[a, b]` (a sphere is a capsule with `a = b`). The
//! distance of two capsules is the distance of their segments minus both radii: exact, and negative by the
//! penetration depth when they overlap (a signed distance). Capsule–plane is signed too. Capsule–box is the
//! segment–box distance minus the radius: exact outside, `-r` when the core touches or enters the box (like
//! parry's `distance`, 0 for overlapping shapes), so it is negative whenever they overlap, but not the penetration
//! depth.
//!
//! Segment–segment closest points: C. Ericson, *Real-Time Collision Detection* (2005) §5.1.9
//! (`ClosestPtSegmentSegment`), after V. J. Lumelsky, Information Processing Letters 21(2), 1985.

use nalgebra::{Isometry3, Point3, Vector3};
use parry3d_f64::{
    query,
    shape::{Capsule as ParryCapsule, Cuboid, Segment},
};

/// Below this squared length (m²) a segment counts as a point.
const DEGENERATE_SQ: f64 = 1e-18;

/// A capsule: a segment from `a` to `b` (m) and a radius `r` (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// One end of the core segment, m.
    pub a: Vector3<f64>,
    /// The other end, m.
    pub b: Vector3<f64>,
    /// Radius, m (≥ 0).
    pub r: f64,
}

impl Capsule {
    /// A capsule at the origin of zero size.
    pub const ZERO: Capsule = Capsule { a: Vector3::new(0.0, 0.0, 0.0), b: Vector3::new(0.0, 0.0, 0.0), r: 0.0 };
}

/// The squared distance between the segments `[p1, q1]` and `[p2, q2]`, m².
pub fn segment_segment_sq(p1: &Vector3<f64>, q1: &Vector3<f64>, p2: &Vector3<f64>, q2: &Vector3<f64>) -> f64 {
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    let f = d2.dot(&r);
    let (s, t) = if a <= DEGENERATE_SQ && e <= DEGENERATE_SQ {
        (0.0, 0.0)
    } else if a <= DEGENERATE_SQ {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= DEGENERATE_SQ {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            // Parallel segments (denominator 0): any s works; take 0.
            let mut s = if denom > 0.0 { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    let c1 = p1 + d1 * s;
    let c2 = p2 + d2 * t;
    (c1 - c2).norm_squared()
}

/// The signed distance between two capsules, m (negative by the penetration depth when they overlap).
#[inline]
pub fn capsule_capsule(c1: &Capsule, c2: &Capsule) -> f64 {
    segment_segment_sq(&c1.a, &c1.b, &c2.a, &c2.b).sqrt() - c1.r - c2.r
}

/// The signed distance from a capsule to the plane `n·x = offset` (unit normal `n`, m), positive on the side the
/// normal points to.
#[inline]
pub fn capsule_plane(c: &Capsule, n: &Vector3<f64>, offset: f64) -> f64 {
    n.dot(&c.a).min(n.dot(&c.b)) - offset - c.r
}

/// A box: a cuboid of half extents (m) at a pose.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxShape {
    /// The box's centre and orientation, m.
    pub pose: Isometry3<f64>,
    /// parry's cuboid (half extents, m).
    pub cuboid: Cuboid,
}

/// The distance from a capsule to a box, m: the segment–box distance ([`segment_box_sq`], closed form) minus the
/// radius (see the module documentation: `-r` when the core touches or enters the box); NaN for a non-finite
/// capsule.
pub fn capsule_box(c: &Capsule, b: &BoxShape) -> f64 {
    let a = b.pose.inverse_transform_point(&Point3::from(c.a)).coords;
    let e = b.pose.inverse_transform_point(&Point3::from(c.b)).coords;
    segment_box_sq(&a, &e, &b.cuboid.half_extents).sqrt() - c.r
}

/// The squared distance from the segment `[a, b]` to the axis-aligned box `[-h, h]` about the origin (all in the
/// box's frame), m²; 0 when the segment touches or enters the box; NaN when an end is not finite.
///
/// Along the segment `p(t) = a + t·(b − a)`, `g(t) = Σᵢ max(|pᵢ(t)| − hᵢ, 0)²` is convex and, between the (at most
/// six) parameters where a coordinate crosses a face plane `pᵢ = ±hᵢ`, a single quadratic. Its minimum is the
/// least over those intervals of the quadratic's minimiser clamped into the interval, evaluated exactly.
pub fn segment_box_sq(a: &Vector3<f64>, b: &Vector3<f64>, h: &Vector3<f64>) -> f64 {
    if !(a.iter().chain(b.iter()).all(|v| v.is_finite())) {
        return f64::NAN;
    }
    let d = b - a;
    let g = |t: f64| -> f64 {
        (0..3)
            .map(|i| {
                let over = (a[i] + t * d[i]).abs() - h[i];
                if over > 0.0 { over * over } else { 0.0 }
            })
            .sum()
    };
    // Interval ends: 0, 1 and every crossing of a face plane inside (0, 1), sorted.
    let mut ts = [0.0f64; 8];
    let mut n = 1;
    for i in 0..3 {
        if d[i] != 0.0 {
            for face in [-h[i], h[i]] {
                let t = (face - a[i]) / d[i];
                if t > 0.0 && t < 1.0 {
                    ts[n] = t;
                    n += 1;
                }
            }
        }
    }
    ts[n] = 1.0;
    n += 1;
    ts[..n].sort_unstable_by(f64::total_cmp);
    let mut best = g(0.0).min(g(1.0));
    for k in 0..n - 1 {
        let (t0, t1) = (ts[k], ts[k + 1]);
        if t1 <= t0 {
            continue;
        }
        // The quadratic of this interval: the coordinates outside their slab at its middle, each against its face.
        let tm = 0.5 * (t0 + t1);
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..3 {
            let pm = a[i] + tm * d[i];
            let c = if pm > h[i] {
                a[i] - h[i]
            } else if pm < -h[i] {
                a[i] + h[i]
            } else {
                continue;
            };
            num -= c * d[i];
            den += d[i] * d[i];
        }
        let t = if den > 0.0 { (num / den).clamp(t0, t1) } else { t0 };
        best = best.min(g(t));
    }
    best
}

/// parry's segment–cuboid distance (GJK) minus the radius, m: the independent reference of [`capsule_box`] (0 before
/// the radius when the core touches or enters the box).
pub fn parry_capsule_box(c: &Capsule, b: &BoxShape) -> f64 {
    let a = b.pose.inverse_transform_point(&Point3::from(c.a));
    let e = b.pose.inverse_transform_point(&Point3::from(c.b));
    let id = Isometry3::identity();
    let d = query::distance(&id, &Segment::new(a, e), &id, &b.cuboid).unwrap_or(0.0);
    d - c.r
}

/// parry's own capsule–capsule distance (GJK on the capsules' support maps), m; 0 when they overlap. The
/// independent reference of [`capsule_capsule`].
pub fn parry_capsule_capsule(c1: &Capsule, c2: &Capsule) -> f64 {
    let id = Isometry3::identity();
    let s1 = ParryCapsule::new(Point3::from(c1.a), Point3::from(c1.b), c1.r);
    let s2 = ParryCapsule::new(Point3::from(c2.a), Point3::from(c2.b), c2.r);
    query::distance(&id, &s1, &id, &s2).unwrap_or(0.0)
}

/// parry's segment–segment distance (its closed form) minus both radii, m: signed like [`capsule_capsule`].
pub fn parry_segments_minus_radii(c1: &Capsule, c2: &Capsule) -> f64 {
    let id = Isometry3::identity();
    let s1 = Segment::new(Point3::from(c1.a), Point3::from(c1.b));
    let s2 = Segment::new(Point3::from(c2.a), Point3::from(c2.b));
    query::distance(&id, &s1, &id, &s2).unwrap_or(0.0) - c1.r - c2.r
}
