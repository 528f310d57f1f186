//! Bodies: the NACA0012 fish of Sun, Colagrossi & Zhang (2018) (model.md, "The fish"), and thin
//! plates, as moving, deforming walls of ghost particles.
//!
//! Geometry (`naca`) and prescribed kinematics (`fish`) are pure functions of the body frame and
//! time. A [`Body`] adds the rigid motion of its frame, its ghost particles' material
//! coordinates, the thin-body pair cut (model.md, "Bodies thinner than the kernel") and the
//! force, torque and power the fluid exchanges with it (model.md eqs. 20–21).
//!
//! Frames: body-frame x runs from the head (0) to the tail (L) along the undeformed midline, y
//! across it. A lab point is r = X + R(φ) q, X the head, φ = heading + π, so at heading 0 the
//! head points to +x and the tail trails behind it.

pub mod fish;
pub mod naca;

use crate::case::{BodyCfg, Dof, Shape};
use crate::V2;
use fish::Undulation;
use naca::Naca;
use std::f64::consts::PI;

/// Force, torque and power of the fluid on a body at the last right-hand side.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyForce {
    /// Total force of the fluid on the body (N/m), eq. 20 with model.md's sign and K.
    pub f: V2,
    /// Its pressure part (N/m).
    pub f_pressure: V2,
    /// Its viscous part (N/m).
    pub f_viscous: V2,
    /// Torque about the body's centroid (N), eq. 21.
    pub torque: f64,
    /// Power the body spends on the fluid, Σ (force on the fluid)·u_ghost (W/m).
    pub power: f64,
}

impl BodyForce {
    /// self += w · o.
    pub fn add_scaled(&mut self, w: f64, o: &BodyForce) {
        self.f += o.f * w;
        self.f_pressure += o.f_pressure * w;
        self.f_viscous += o.f_viscous * w;
        self.torque += o.torque * w;
        self.power += o.power * w;
    }
}

/// One body of a run.
#[derive(Clone, Debug)]
pub struct Body {
    pub name: String,
    /// Body length L (m).
    pub length: f64,
    /// Half-thickness law: NACA or a plate of constant half-thickness (m).
    pub naca: Option<Naca>,
    pub plate_half: f64,
    pub undulation: Option<Undulation>,
    /// φ = heading + π (rad): the rotation from the body frame to the lab.
    pub phi: f64,
    /// (sin φ, cos φ), fixed with φ at construction: the pair cut turns points into the body
    /// frame for every tested pair, so the rotation is not recomputed there.
    rot: (f64, f64),
    /// Free degrees of freedom [x, y].
    pub free: [bool; 2],
    /// Prescribed velocity of the held degrees of freedom (m/s) and its ramp time (s).
    pub velocity: V2,
    pub ramp: f64,
    /// Initial head position (m).
    pub x0: V2,
    /// Mass per metre of span (kg/m).
    pub mass: f64,
    /// Area of the outline (m²).
    pub area: f64,
    pub no_slip: bool,
    /// The thin-body cut acts on pairs crossing the midline at x ≥ `x_cut` (m): from the
    /// thickest section to the tail, where the body is thinner than the kernel support 2h.
    /// Ahead of it the body is thick enough to keep the two sides apart by itself (and the
    /// round nose must not be cut: fluid ahead of it sees both halves). L = no cut.
    pub x_cut: f64,
    /// Head position X (m), velocity V (m/s), acceleration A (m/s²) of the body frame.
    pub x: V2,
    pub v: V2,
    pub a: V2,
    /// Index of the first ghost particle; the body's ghosts are contiguous.
    pub first: usize,
    /// Material coordinates (s, n) of each ghost (m).
    pub mat: Vec<V2>,
    /// Side of the midline whose fluid sees the ghost: ±1 where the cut acts (s ≥ x_cut), 0 (both)
    /// ahead of it.
    pub side: Vec<i8>,
    /// Material points filling the outline (one per Δx² of area): the body's shape, for its
    /// centroid.
    pub shape: Vec<V2>,
    /// Force, torque and power at the last right-hand side.
    pub force: BodyForce,
    /// Their integrator-weighted mean over the last step, Σ_s b_s F_s: the force whose impulse
    /// moved the body over the step (what the series reports).
    pub step_force: BodyForce,
    /// Centroid of the deformed body in the lab (m), for the torque.
    pub centroid: V2,
}

/// Smooth ramp ρ(t) from 0 to 1 over τ (a2's shape), its time integral and derivative.
fn ramp(t: f64, tau: f64) -> (f64, f64, f64) {
    if tau <= 0.0 {
        return (1.0, t.max(0.0), 0.0);
    }
    if t <= 0.0 {
        (0.0, 0.0, 0.0)
    } else if t <= tau {
        let w = 2.0 * PI / tau;
        (
            t / tau - (w * t).sin() / (2.0 * PI),
            t * t / (2.0 * tau) + ((w * t).cos() - 1.0) * tau / (4.0 * PI * PI),
            (1.0 - (w * t).cos()) / tau,
        )
    } else {
        (1.0, 0.5 * tau + (t - tau), 0.0)
    }
}

impl Body {
    /// The body of a case entry, with its ghosts' material points on a lattice of spacing `dx`
    /// (not yet placed in the particle arrays: `first` is set by the caller).
    pub fn from_cfg(c: &BodyCfg, rho0: f64, dx: f64, support: f64) -> Body {
        let l = c.length;
        let (naca, plate_half) = match c.shape {
            Shape::Naca0012 => (Some(Naca::naca0012(l, c.trailing_edge)), 0.0),
            Shape::Plate => (None, 0.5 * c.thickness.unwrap_or(dx)),
        };
        let area = match &naca {
            Some(n) => n.area_and_centroid().0,
            None => 2.0 * plate_half * l,
        };
        let undulation = c.undulation.as_ref().map(|u| Undulation {
            length: l,
            period: u.period,
            wavelength: u.wavelength * l,
            h_max: u.h_max * l,
            t0: u.t0.unwrap_or(u.period),
        });
        let pts: Vec<(f64, f64)> = match &naca {
            Some(n) => n.fill(dx),
            None => fill_columns(l, dx, |_| plate_half),
        };
        let half = |x: f64| match &naca {
            Some(n) => n.half_thickness(x),
            None => plate_half,
        };
        let x_cut = if !c.thin_body_cut {
            l
        } else {
            // From the thickest section aft, the first x where 2 y_t < 2h.
            let m = 2000;
            let xs = |k: usize| l * k as f64 / m as f64;
            let k_max = (0..=m).max_by(|&a, &b| half(xs(a)).total_cmp(&half(xs(b)))).unwrap_or(0);
            let k_max = if naca.is_none() { 0 } else { k_max };
            (k_max..=m).map(xs).find(|&x| 2.0 * half(x) < support).unwrap_or(l)
        };
        // Ghosts: ahead of x_cut the fill of the outline, seen from both sides; from x_cut aft
        // each side has its own `layers` of ghosts, stacked from its face of the outline inwards
        // (through the midline and beyond the other face where the body is thinner than the
        // kernel), and seen only by the fluid on that side: each side keeps a full kernel
        // support and the pressure jump across the body.
        let layers = (support / dx - 1e-9).ceil().max(1.0) as usize;
        let mut mat = Vec::with_capacity(pts.len());
        let mut side = Vec::with_capacity(pts.len());
        for &(s, n) in &pts {
            if s < x_cut {
                mat.push(V2::new(s, n));
                side.push(0);
            }
        }
        let ni = (l / dx).ceil() as usize;
        for i in 0..ni {
            let s = (i as f64 + 0.5) * dx;
            if s < x_cut || s > l {
                continue;
            }
            let yt = half(s);
            for sd in [1i8, -1] {
                for k in 0..layers {
                    mat.push(V2::new(s, sd as f64 * (yt - (k as f64 + 0.5) * dx)));
                    side.push(sd);
                }
            }
        }
        let shape: Vec<V2> = pts.iter().map(|&(s, n)| V2::new(s, n)).collect();
        let x0 = V2::new(c.head[0], c.head[1]);
        let mut b = Body {
            name: c.name.clone(),
            length: l,
            naca,
            plate_half,
            undulation,
            phi: c.heading.to_radians() + PI,
            rot: (c.heading.to_radians() + PI).sin_cos(),
            free: [c.free.contains(&Dof::X), c.free.contains(&Dof::Y)],
            velocity: V2::new(c.velocity[0], c.velocity[1]),
            ramp: c.ramp,
            x0,
            mass: c.mass.unwrap_or(rho0 * area),
            area,
            no_slip: c.condition == crate::case::WallCondition::NoSlip,
            x_cut,
            x: x0,
            v: V2::zeros(),
            a: V2::zeros(),
            first: 0,
            mat,
            side,
            shape,
            force: BodyForce::default(),
            step_force: BodyForce::default(),
            centroid: x0,
        };
        b.prescribe(0.0);
        b
    }

    /// Set the held degrees of freedom to the prescribed motion at time t.
    pub fn prescribe(&mut self, t: f64) {
        let (r, ri, rd) = ramp(t, self.ramp);
        for k in 0..2 {
            if !self.free[k] {
                self.x[k] = self.x0[k] + self.velocity[k] * ri;
                self.v[k] = self.velocity[k] * r;
                self.a[k] = self.velocity[k] * rd;
            }
        }
    }

    /// Rotation body → lab.
    #[inline]
    fn rot(&self) -> (f64, f64) {
        self.rot
    }

    /// Lab vector of a body-frame vector.
    #[inline]
    pub fn to_lab_vec(&self, q: V2) -> V2 {
        let (s, c) = self.rot();
        V2::new(c * q.x - s * q.y, s * q.x + c * q.y)
    }

    /// Body-frame coordinates of a lab point.
    #[inline]
    pub fn to_body(&self, r: V2) -> V2 {
        let (s, c) = self.rot();
        let d = r - self.x;
        V2::new(c * d.x + s * d.y, -s * d.x + c * d.y)
    }

    /// Midline deflection h(x, t) in the body frame (m).
    #[inline]
    pub fn midline(&self, x: f64, t: f64) -> f64 {
        match &self.undulation {
            Some(u) => u.h(x, t),
            None => 0.0,
        }
    }

    /// Half-thickness of the outline at body-frame x (m).
    pub fn half_thickness(&self, x: f64) -> f64 {
        match &self.naca {
            Some(n) => n.half_thickness(x),
            None if (0.0..=self.length).contains(&x) => self.plate_half,
            None => 0.0,
        }
    }

    /// Lab position, velocity and acceleration of ghost k at time t, with the frame's current
    /// X, V, A (analytic derivatives, model.md "The fish").
    pub fn ghost(&self, k: usize, t: f64) -> (V2, V2, V2) {
        self.material_point(self.mat[k], t)
    }

    /// Lab centroid of the deformed shape at time t (m).
    pub fn centroid_at(&self, t: f64) -> V2 {
        let c: V2 = self.shape.iter().map(|&m| self.material_point(m, t).0).sum();
        c / self.shape.len().max(1) as f64
    }

    /// Lab position, velocity and acceleration of material point m = (s, n) at time t.
    pub fn material_point(&self, m: V2, t: f64) -> (V2, V2, V2) {
        let (q, qv, qa) = match &self.undulation {
            Some(u) => u.point(m.x, m.y, t),
            None => (m, V2::zeros(), V2::zeros()),
        };
        (self.x + self.to_lab_vec(q), self.v + self.to_lab_vec(qv), self.a + self.to_lab_vec(qa))
    }

    /// The closed, deformed outline in the lab at time t: `n` points along each side.
    pub fn outline(&self, t: f64, n: usize) -> Vec<V2> {
        let l = self.length;
        let point = |s: f64, sign: f64| -> V2 {
            let yt = self.half_thickness(s) * sign;
            let q = match &self.undulation {
                Some(u) => u.point(s, yt, t).0,
                None => V2::new(s, yt),
            };
            self.x + self.to_lab_vec(q)
        };
        // Cosine spacing resolves the round nose.
        let s_of = |k: usize| 0.5 * l * (1.0 - (PI * k as f64 / n as f64).cos());
        let mut out: Vec<V2> = (0..=n).map(|k| point(s_of(k), 1.0)).collect();
        out.extend((0..=n).rev().map(|k| point(s_of(k), -1.0)));
        out.push(out[0]);
        out
    }

    /// Lab bounding box of the body at its initial position, grown by `margin` (m).
    pub fn bounding_box(&self, margin: f64) -> (V2, V2) {
        let (ylo, yhi) = self.frame_box(margin);
        let mut lo = V2::repeat(f64::INFINITY);
        let mut hi = V2::repeat(f64::NEG_INFINITY);
        for q in [ylo, V2::new(ylo.x, yhi.y), yhi, V2::new(yhi.x, ylo.y)] {
            let r = self.x0 + self.to_lab_vec(q);
            lo = lo.inf(&r);
            hi = hi.sup(&r);
        }
        (lo, hi)
    }

    /// Body-frame box holding the body at any phase, grown by `margin` (m).
    pub fn frame_box(&self, margin: f64) -> (V2, V2) {
        let y = self.undulation.map_or(0.0, |u| u.h_max) + self.max_half_thickness();
        (V2::new(-margin, -y - margin), V2::new(self.length + margin, y + margin))
    }

    fn max_half_thickness(&self) -> f64 {
        match &self.naca {
            Some(n) => 0.06 * n.chord * n.thickness / 0.12 * 1.01,
            None => self.plate_half,
        }
    }

    /// Whether the segment from lab point a to lab point b crosses this body's midline where the
    /// body is thin (the pair is cut). `sa`, `sb`: the side (±1) of an end that is one of this
    /// body's ghosts, else 0. The segment is clipped to x_cut ≤ x ≤ L, and the side of each
    /// clipped end is the sign of y − h(x, t); a ghost's own end takes its material side.
    #[inline]
    pub fn crosses(&self, a: V2, b: V2, sa: i8, sb: i8, t: f64) -> bool {
        let qa = self.to_body(a);
        let qb = self.to_body(b);
        let l = self.length;
        // Behind the tail the body is an edge of no thickness: a side's ghost layers (which
        // reach past the other face there) are hidden from fluid beyond x = L, or that fluid
        // would count both them and the fluid they overlap.
        if (sa != 0 && qb.x > l) || (sb != 0 && qa.x > l) {
            return true;
        }
        let x0 = self.x_cut;
        let dq = qb - qa;
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        if dq.x.abs() < 1e-14 * l {
            if qa.x < x0 || qa.x > l {
                return false;
            }
        } else {
            let ta = (x0 - qa.x) / dq.x;
            let tb = (l - qa.x) / dq.x;
            let (lo, hi) = if ta < tb { (ta, tb) } else { (tb, ta) };
            t0 = t0.max(lo);
            t1 = t1.min(hi);
            if t0 > t1 {
                return false;
            }
        }
        let side = |tt: f64, s: i8, end: f64| -> f64 {
            if s != 0 && tt == end {
                s as f64
            } else {
                let p = qa + dq * tt;
                p.y - self.midline(p.x, t)
            }
        };
        side(t0, sa, 0.0) * side(t1, sb, 1.0) < 0.0
    }

    /// Side of particle i if it is one of this body's ghosts, else 0.
    #[inline]
    pub fn side_of(&self, i: usize) -> i8 {
        if i >= self.first && i < self.first + self.side.len() {
            self.side[i - self.first]
        } else {
            0
        }
    }

    /// Ghost particle index range.
    pub fn range(&self) -> std::ops::Range<usize> {
        self.first..self.first + self.mat.len()
    }
}

/// Material points filling a strip of half-thickness y_t(s): columns at s = (i + ½)Δx, each
/// holding k = round(2 y_t/Δx) points spaced Δx and centred on the midline.
pub fn fill_columns(length: f64, dx: f64, half: impl Fn(f64) -> f64) -> Vec<(f64, f64)> {
    let mut pts = Vec::new();
    let ni = (length / dx).ceil() as usize;
    for i in 0..ni {
        let s = (i as f64 + 0.5) * dx;
        if s > length {
            break;
        }
        let k = (2.0 * half(s) / dx).round() as usize;
        for j in 0..k {
            pts.push((s, (j as f64 - 0.5 * (k as f64 - 1.0)) * dx));
        }
    }
    pts
}

/// The thin-body pair cut for a pair loop: per-particle bit masks of the bodies whose frame box
/// (grown by the kernel support) holds the particle, and the stage time.
#[derive(Clone, Copy)]
pub struct Cut<'a> {
    pub mask: &'a [u32],
    pub bodies: &'a [Body],
    pub t: f64,
}

impl Cut<'_> {
    /// Whether the pair (i at xi, j at xj) is cut by a body.
    #[inline]
    pub fn blocked(&self, i: usize, j: usize, xi: V2, xj: V2) -> bool {
        let mut m = self.mask[i] & self.mask[j];
        while m != 0 {
            let b = m.trailing_zeros() as usize;
            m &= m - 1;
            let body = &self.bodies[b];
            if body.x_cut < body.length && body.crosses(xi, xj, body.side_of(i), body.side_of(j), self.t) {
                return true;
            }
        }
        false
    }
}
