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
//!
//! Rigid motion (model.md eqs. 22–23). With yaw held the frame's degrees of freedom are the
//! head's x and y (prescribed, or free: M a_c = M g + F for the centroid, whose acceleration is
//! the head's plus the deformation's, A + R q̈_c). With yaw free the body turns about the
//! centroid r_c of its deformed shape and its translational degrees of freedom are the
//! centroid's: M dv_c/dt = M g + F, and about r_c dH/dt = T with
//! H = I_c ω + Σ m (q − q_c) × (q̇ − q̇_c), i.e. I_c α = T − İ_c ω − Σ m (q − q_c) × (q̈ − q̈_c):
//! model.md's d(I_c ω)/dt = T plus the angular momentum of the prescribed deformation relative to
//! the frame (zero for a rigid body; for the undulating fish it is the yaw recoil). I_c, İ_c and
//! the deformation term come from the deformed shape at each stage.

pub mod fish;
pub mod naca;

pub mod options;

use crate::V2;
use fish::Undulation;
use naca::Naca;
use options::{Coupling, PressureForm, PressureReference, TailGhosts};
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
    /// The pressure force a uniform 1 Pa would exert (m = N/m per Pa): zero for an exact
    /// quadrature of a closed outline, so its size measures the sum-form's discretisation error.
    pub per_pa: V2,
    /// fx_pressure split by where on the body it acts: the pairs with ghosts of material
    /// coordinate s in each quarter of the length, head first ([0, L/4), …, [3L/4, L]) (N/m).
    /// They sum to fx_pressure less the ambient reference's exact share −A ρ0 g_x (zero under
    /// vertical gravity). A diagnostic: where a change of the numerics moves the thrust.
    pub fx_pressure_quarters: [f64; 4],
}

impl BodyForce {
    /// self += w · o.
    pub fn add_scaled(&mut self, w: f64, o: &BodyForce) {
        self.f += o.f * w;
        self.f_pressure += o.f_pressure * w;
        self.f_viscous += o.f_viscous * w;
        self.torque += o.torque * w;
        self.power += o.power * w;
        self.per_pa += o.per_pa * w;
        for (a, b) in self.fx_pressure_quarters.iter_mut().zip(o.fx_pressure_quarters) {
            *a += b * w;
        }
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
    /// (sin φ, cos φ), set with φ at each placement (`sync`): the pair cut turns points into
    /// the body frame for every tested pair, so the rotation is not recomputed there.
    pub(crate) rot: (f64, f64),
    /// Yaw rate ω = dφ/dt (rad/s) and its rate α (rad/s²); zero while yaw is held.
    pub omega: f64,
    pub alpha: f64,
    /// Free degrees of freedom [x, y, yaw].
    pub free: [bool; 3],
    /// With yaw free: position, velocity and acceleration of the centroid of the deformed shape
    /// (m, m/s, m/s²), the body's translational state (X, V, A of the head follow from it).
    /// With yaw held: the centroid's position only.
    pub rc: V2,
    pub vc: V2,
    pub ac: V2,
    /// Initial centroid (m): where a yaw-free body's held translation starts.
    pub rc0: V2,
    /// Material points for the mass distribution (one per (min(Δx, L/100))² of area, each of
    /// mass M/N): centroid, I_c and the deformation's angular momentum.
    pub mass_pts: Vec<V2>,
    /// The deformed shape's inertia in the body frame at the last placement.
    pub inertia: Inertia,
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
    /// The thin-body cut acts on pairs crossing the midline at x ≥ `x_cut` (m), from the
    /// thickest section or aft of it (`ThinBodyLayout`) to the tail. Ahead of it the round nose
    /// must not be cut (fluid ahead of it sees both halves). L = no cut.
    pub x_cut: f64,
    /// Where the cut ends (m, ≤ L; `bodies.thin_body_cut_to`): aft of it the body is one fill
    /// seen from both sides.
    pub x_cut_end: f64,
    /// What fluid behind the tail sees of the per-side ghosts (`bodies.tail_ghosts`).
    pub tail_ghosts: TailGhosts,
    /// Length ℓ (m) over which the cut fades out at the tail (`bodies.thin_body_fade` × Δx;
    /// model.md, "Bodies thinner than the kernel"); 0 = the sharp cut.
    pub fade: f64,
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
    /// Force, torque and power at the last right-hand side.
    pub force: BodyForce,
    /// Their integrator-weighted mean over the last step, Σ_s b_s F_s: the force whose impulse
    /// moved the body over the step (what the series reports).
    pub step_force: BodyForce,
    /// Centroid of the deformed body in the lab (m), for the torque (= `rc`).
    pub centroid: V2,
    /// How the free degrees of freedom couple to the ghosts' pressure (`bodies.coupling`;
    /// `Implicit` solves them with `jac`).
    pub coupling: Coupling,
    /// K = ∂[F_x, F_y, T]/∂[a_x, a_y, α] at the last right-hand side (kg/m, kg, kg m/m): how the
    /// fluid's force and torque on the body move with the accelerations its ghosts are placed
    /// with, through the ghosts' extrapolated pressure (eq. 19). Filled only with implicit coupling.
    pub jac: [[f64; 3]; 3],
    /// The pressure the force is summed over (`bodies.pressure_reference`): `Ambient` takes the
    /// reference round the body out and adds its exact force.
    pub pressure_reference: PressureReference,
    /// The form of eq. 10 in the pressure force (`bodies.pressure_form`): `Sum` for every pair,
    /// or the fluid particle's own form.
    pub pressure_form: PressureForm,
}

/// Mass distribution of the deformed shape in the body frame at one time, from the body's
/// `mass_pts` (model.md: I_c from the density over the deformed shape).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Inertia {
    /// Centroid q_c (m) and its first and second time derivatives (m/s, m/s²), body frame.
    pub qc: [V2; 3],
    /// Moment of inertia about the centroid I_c (kg m/m) and dI_c/dt (kg m/(m s)).
    pub ic: f64,
    pub ic_dot: f64,
    /// d/dt of the deformation's own angular momentum about the centroid,
    /// Σ m (q − q_c) × (q̈ − q̈_c) (N m/m = N).
    pub h_def_dot: f64,
}

/// k̂ × v.
#[inline]
fn perp(v: V2) -> V2 {
    V2::new(-v.y, v.x)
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
    /// Set the held degrees of freedom to the prescribed motion at time t: with yaw held, the
    /// head's; with yaw free, the centroid's (a body turning about its centroid). Held yaw keeps
    /// the heading (ω = α = 0).
    pub fn prescribe(&mut self, t: f64) {
        let (r, ri, rd) = ramp(t, self.ramp);
        for k in 0..2 {
            if !self.free[k] {
                let (x, v, a) = if self.free[2] {
                    (&mut self.rc, &mut self.vc, &mut self.ac)
                } else {
                    (&mut self.x, &mut self.v, &mut self.a)
                };
                let start = if self.free[2] { self.rc0[k] } else { self.x0[k] };
                x[k] = start + self.velocity[k] * ri;
                v[k] = self.velocity[k] * r;
                a[k] = self.velocity[k] * rd;
            }
        }
        if !self.free[2] {
            self.omega = 0.0;
            self.alpha = 0.0;
        }
    }

    /// The integrated rigid state: generalised positions, velocities and accelerations of
    /// [x, y, φ] — the head's x, y with yaw held, the centroid's with yaw free.
    pub fn dofs(&self) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let (x, v, a) = if self.free[2] {
            (self.rc, self.vc, self.ac)
        } else {
            (self.x, self.v, self.a)
        };
        ([x.x, x.y, self.phi], [v.x, v.y, self.omega], [a.x, a.y, self.alpha])
    }

    /// Set the free entries of the rigid state (held ones are left to `prescribe`).
    pub fn set_dofs(&mut self, p: [f64; 3], v: [f64; 3]) {
        let yaw = self.free[2];
        for k in 0..2 {
            if self.free[k] {
                if yaw {
                    self.rc[k] = p[k];
                    self.vc[k] = v[k];
                } else {
                    self.x[k] = p[k];
                    self.v[k] = v[k];
                }
            }
        }
        if yaw {
            self.phi = p[2];
            self.omega = v[2];
        }
    }

    /// Take `o`'s motion and mass distribution: its rigid state and rates, mass points and
    /// inertia, and its last forces (a refined run's coarser copy of a body that the finest
    /// level carries, `refine::Hierarchy`). The ghosts are `o`'s own business.
    pub fn take_motion(&mut self, o: &Body) {
        self.phi = o.phi;
        self.rot = o.rot;
        self.omega = o.omega;
        self.alpha = o.alpha;
        self.rc = o.rc;
        self.vc = o.vc;
        self.ac = o.ac;
        self.rc0 = o.rc0;
        self.mass_pts.clone_from(&o.mass_pts);
        self.inertia = o.inertia;
        self.mass = o.mass;
        self.x = o.x;
        self.v = o.v;
        self.a = o.a;
        self.centroid = o.centroid;
        self.force = o.force;
        self.step_force = o.step_force;
        self.jac = o.jac;
    }

    /// Bring the derived state to time t: the deformed shape's inertia, the rotation, and, with
    /// yaw free, the head's X, V, A from the centroid's state
    /// (X = r_c − R q_c, V = v_c − ω k̂×R q_c − R q̇_c,
    /// A = a_c − α k̂×R q_c + ω² R q_c − 2ω k̂×R q̇_c − R q̈_c); then the lab centroid.
    pub fn sync(&mut self, t: f64) {
        self.restore_cached(t);
        let [q0, q1, q2] = self.inertia.qc.map(|q| self.to_lab_vec(q));
        if self.free[2] {
            let (w, al) = (self.omega, self.alpha);
            self.x = self.rc - q0;
            self.v = self.vc - perp(q0) * w - q1;
            self.a = self.ac - perp(q0) * al + q0 * (w * w) - perp(q1) * (2.0 * w) - q2;
            self.centroid = self.rc;
        } else {
            self.centroid = self.x + q0;
            self.rc = self.centroid;
        }
    }

    /// Recompute what `sync` caches (rotation, inertia at time t) without touching the state
    /// (also after a checkpoint's rigid state was read back).
    pub fn restore_cached(&mut self, t: f64) {
        self.rot = self.phi.sin_cos();
        self.inertia = self.inertia_at(t);
    }

    /// Accelerations of the free degrees of freedom from the last force and torque, for gravity
    /// g (model.md eqs. 22–23; the module doc has the frame terms). With `implicit` the force is
    /// F0 + K (a − a_p), a_p the accelerations the ghosts were placed with (`jac`), and the free
    /// rows of M a = M g + F(a) + … are solved for a; the force and torque kept for the series are
    /// F(a), the ones that move the body.
    pub fn accelerate(&mut self, g: V2) {
        if self.coupling == Coupling::Implicit && self.free.iter().any(|&f| f) && self.accelerate_implicit(g) {
            return;
        }
        let lin = g + self.force.f / self.mass;
        if self.free[2] {
            for k in 0..2 {
                if self.free[k] {
                    self.ac[k] = lin[k];
                }
            }
            let i = &self.inertia;
            self.alpha = (self.force.torque - i.ic_dot * self.omega - i.h_def_dot) / i.ic;
        } else {
            // The head moves with the centroid less the deformation's own acceleration R q̈_c
            // (zero along x for a body symmetric about its midline, so surge is F/M).
            let q2 = self.to_lab_vec(self.inertia.qc[2]);
            for k in 0..2 {
                if self.free[k] {
                    self.a[k] = lin[k] - q2[k];
                }
            }
        }
    }

    /// The implicit solve; false (nothing changed) if M − K is singular.
    fn accelerate_implicit(&mut self, g: V2) -> bool {
        let (_, _, ap) = self.dofs();
        let yaw = self.free[2];
        let q2 = if yaw {
            V2::zeros()
        } else {
            self.to_lab_vec(self.inertia.qc[2])
        };
        let i = self.inertia;
        let m = [self.mass, self.mass, i.ic];
        let rhs0 = [
            self.force.f.x + self.mass * (g.x - q2.x),
            self.force.f.y + self.mass * (g.y - q2.y),
            self.force.torque - i.ic_dot * self.omega - i.h_def_dot,
        ];
        let k = self.jac;
        let mut a = nalgebra::Matrix3::<f64>::zeros();
        let mut b = nalgebra::Vector3::<f64>::zeros();
        for r in 0..3 {
            if !self.free[r] {
                a[(r, r)] = 1.0;
                b[r] = ap[r];
                continue;
            }
            b[r] = rhs0[r];
            for c in 0..3 {
                if self.free[c] {
                    a[(r, c)] = if r == c { m[r] } else { 0.0 } - k[r][c];
                    b[r] -= k[r][c] * ap[c];
                }
            }
        }
        // M − K is M plus the ghosts' added mass (K is negative semi-definite): invertible.
        let Some(sol) = a.lu().solve(&b) else {
            return false;
        };
        let mut df = [0.0; 3];
        for (r, d) in df.iter_mut().enumerate() {
            for c in 0..3 {
                if self.free[c] {
                    *d += k[r][c] * (sol[c] - ap[c]);
                }
            }
        }
        self.force.f += V2::new(df[0], df[1]);
        self.force.f_pressure += V2::new(df[0], df[1]);
        self.force.torque += df[2];
        for c in 0..2 {
            if self.free[c] {
                if yaw {
                    self.ac[c] = sol[c];
                } else {
                    self.a[c] = sol[c];
                }
            }
        }
        if yaw {
            self.alpha = sol[2];
        }
        true
    }

    /// Inertia of the deformed shape at time t, body frame (mass M spread evenly over
    /// `mass_pts`).
    pub fn inertia_at(&self, t: f64) -> Inertia {
        let n = self.mass_pts.len().max(1) as f64;
        let m = self.mass / n;
        let pts: Vec<(V2, V2, V2)> = self
            .mass_pts
            .iter()
            .map(|p| match &self.undulation {
                Some(u) => u.point(p.x, p.y, t),
                None => (*p, V2::zeros(), V2::zeros()),
            })
            .collect();
        let mut qc = [V2::zeros(); 3];
        for (q, q1, q2) in &pts {
            qc[0] += q;
            qc[1] += q1;
            qc[2] += q2;
        }
        let qc = qc.map(|q| q / n);
        let (mut ic, mut ic_dot, mut h_def_dot) = (0.0, 0.0, 0.0);
        for (q, q1, q2) in &pts {
            let (d, d1, d2) = (q - qc[0], q1 - qc[1], q2 - qc[2]);
            ic += m * d.norm_squared();
            ic_dot += 2.0 * m * d.dot(&d1);
            h_def_dot += m * (d.x * d2.y - d.y * d2.x);
        }
        Inertia {
            qc,
            ic,
            ic_dot,
            h_def_dot,
        }
    }

    /// Angular momentum about the centroid of the body's mass points at time t (N m s/m),
    /// H = Σ m (r − r_c) × (v − v_c), from their lab velocities (a check of the yaw dynamics).
    ///
    /// Test oracle: the reference the fast form is tested against; not called by the solver.
    #[doc(hidden)]
    pub fn angular_momentum(&self, t: f64) -> f64 {
        let m = self.mass / self.mass_pts.len().max(1) as f64;
        let pv: Vec<(V2, V2)> = self
            .mass_pts
            .iter()
            .map(|&p| {
                let (x, v, _) = self.material_point(p, t);
                (x, v)
            })
            .collect();
        let n = pv.len().max(1) as f64;
        let rc = pv.iter().map(|p| p.0).sum::<V2>() / n;
        let vc = pv.iter().map(|p| p.1).sum::<V2>() / n;
        pv.iter()
            .map(|(x, v)| {
                let (d, w) = (x - rc, v - vc);
                m * (d.x * w.y - d.y * w.x)
            })
            .sum()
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

    /// h(x, t) and ∂h/∂x (m, –) in the body frame.
    #[inline]
    pub fn midline_and_slope(&self, x: f64, t: f64) -> (f64, f64) {
        match &self.undulation {
            Some(u) => {
                let d = u.deflection(x, t);
                (d[0], d[3])
            }
            None => (0.0, 0.0),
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
    /// Whether lab point r lies inside the deformed outline at its last placement, at time t.
    pub fn contains(&self, r: V2, t: f64) -> bool {
        let q = self.to_body(r);
        if !(0.0..=self.length).contains(&q.x) {
            return false;
        }
        let half = match &self.naca {
            Some(n) => n.half_thickness(q.x),
            None => self.plate_half,
        };
        (q.y - self.midline(q.x, t)).abs() < half
    }

    pub fn ghost(&self, k: usize, t: f64) -> (V2, V2, V2) {
        self.material_point(self.mat[k], t)
    }

    /// Lab position, velocity and acceleration of material point m = (s, n) at time t, with the
    /// frame's current X, V, A, φ, ω, α: r = X + Rq, v = V + Rq̇ + ω k̂×Rq,
    /// a = A + Rq̈ + α k̂×Rq − ω² Rq + 2ω k̂×Rq̇.
    pub fn material_point(&self, m: V2, t: f64) -> (V2, V2, V2) {
        let (q, qv, qa) = match &self.undulation {
            Some(u) => u.point(m.x, m.y, t),
            None => (m, V2::zeros(), V2::zeros()),
        };
        let (rq, rv, ra) = (self.to_lab_vec(q), self.to_lab_vec(qv), self.to_lab_vec(qa));
        let (w, al) = (self.omega, self.alpha);
        if w == 0.0 && al == 0.0 {
            return (self.x + rq, self.v + rv, self.a + ra);
        }
        (
            self.x + rq,
            self.v + rv + perp(rq) * w,
            self.a + ra + perp(rq) * al - rq * (w * w) + perp(rv) * (2.0 * w),
        )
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
        self.lab_box(self.x0, self.frame_box(margin))
    }

    /// Lab bounding box (m) of the body-frame box (lo, hi) with the head at `head`.
    pub fn lab_box(&self, head: V2, (ylo, yhi): (V2, V2)) -> (V2, V2) {
        let mut lo = V2::repeat(f64::INFINITY);
        let mut hi = V2::repeat(f64::NEG_INFINITY);
        for q in [ylo, V2::new(ylo.x, yhi.y), yhi, V2::new(yhi.x, ylo.y)] {
            let r = head + self.to_lab_vec(q);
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

    /// Whether lab point x lies in the body-frame box (lo, hi) of `frame_box`.
    #[inline]
    pub fn in_frame_box(&self, x: V2, (lo, hi): (V2, V2)) -> bool {
        let q = self.to_body(x);
        q.x >= lo.x && q.x <= hi.x && q.y >= lo.y && q.y <= hi.y
    }

    fn max_half_thickness(&self) -> f64 {
        match &self.naca {
            Some(n) => 0.06 * n.chord * n.thickness / 0.12 * 1.01,
            None => self.plate_half,
        }
    }

    /// Whether the segment from lab point a to lab point b crosses this body's midline where the
    /// body is thin (the pair is cut). `sa`, `sb`: the side (±1) of an end that is one of this
    /// body's ghosts, else 0. The segment is clipped to x_cut ≤ x ≤ x_cut_end (L unless
    /// `thin_body_cut_to` ends the cut ahead of the tail), and the side of each
    /// clipped end is the sign of y − h(x, t); a ghost's own end takes its material side.
    /// Behind the tail (x > L) the body is an edge of no thickness and each side's ghost layers
    /// reach past the other face, so fluid there would count both them and the fluid they
    /// overlap: with `tail_own_side` false (`tail_ghosts = "hidden"`) the per-side ghosts are
    /// hidden from it; with it true (`"own_side"`) such fluid takes the side of its own position
    /// against the midline's tangent at the tail, and a pair with it is cut when the other end
    /// (a ghost's material side, or a point of [x_cut, L] against the midline there, or the
    /// segment's point at x_cut) is on the other side; two particles behind the tail are never cut.
    #[inline]
    pub fn crosses(&self, a: V2, b: V2, sa: i8, sb: i8, t: f64) -> bool {
        let qa = self.to_body(a);
        let qb = self.to_body(b);
        let l = self.length;
        let x0 = self.x_cut;
        if self.tail_ghosts == TailGhosts::OwnSide {
            let (fa, fb) = (sa == 0 && qa.x > l, sb == 0 && qb.x > l);
            if fa && fb {
                return false;
            }
            if fa || fb {
                let (e, o, so) = if fa { (qa, qb, sb) } else { (qb, qa, sa) };
                let (h_l, slope) = self.midline_and_slope(l, t);
                let side_e = e.y - (h_l + slope * (e.x - l));
                let side_o = if so != 0 {
                    so as f64
                } else if o.x >= x0 {
                    o.y - self.midline(o.x, t)
                } else {
                    let p = o + (e - o) * ((x0 - o.x) / (e.x - o.x));
                    p.y - self.midline(p.x, t)
                };
                return side_e * side_o < 0.0;
            }
        } else if (sa != 0 && qb.x > l) || (sb != 0 && qa.x > l) {
            return true;
        }
        if sa == 0 && sb == 0 && self.beyond_midline(qa, qb) {
            return false;
        }
        let dq = qb - qa;
        let Some((t0, t1)) = clip(qa, dq, x0, self.x_cut_end, l) else {
            return false;
        };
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

    /// How strongly the pair (a, b) is cut, in [0, 1] (1: no interaction), with `fade` > 0: the
    /// sharp cut of `crosses` made continuous in the particles' positions, so that no pair's
    /// weight jumps from one step to the next (model.md, "Bodies thinner than the kernel").
    /// With `fade` = 0, `tail_ghosts = "own_side"` or a cut that ends ahead of the tail, 1 if
    /// `crosses`, else 0. Otherwise, with ℓ = `fade`, ε = ℓ/2, R(x) = S((x − (L − ℓ))/ℓ) and
    /// S the smoothstep on [0, 1]:
    /// - fluid–fluid (and a ghost of neither side): a segment that crosses the midline at x_c in
    ///   [x_cut, L] is cut by (1 − R(x_c)) S(|y_a − h|/ε) S(|y_b − h|/ε), each end's factor 1
    ///   outside [x_cut, L]: the cut fades out over the last ℓ of the tail, and for a particle
    ///   within ε of the midline, which a thin tail lets fluid cross;
    /// - fluid f at x_f ≥ x_cut and a ghost of side s: R(x_f) on the ghost's own side,
    ///   max(S(|y_f − h|/ε), R(x_f)) on the other (both R on the midline); so the per-side
    ///   ghosts fade from the fluid that nears the tip, and are hidden behind it, as with the
    ///   sharp cut. Fluid ahead of x_cut keeps the sharp rule.
    #[inline]
    pub fn cut_strength(&self, a: V2, b: V2, sa: i8, sb: i8, t: f64) -> f64 {
        let l = self.length;
        let ell = self.fade;
        if ell <= 0.0 || self.tail_ghosts == TailGhosts::OwnSide || self.x_cut_end < l {
            return if self.crosses(a, b, sa, sb, t) { 1.0 } else { 0.0 };
        }
        let eps = 0.5 * ell;
        let x0 = self.x_cut;
        let smooth = |z: f64| {
            let z = z.clamp(0.0, 1.0);
            z * z * (3.0 - 2.0 * z)
        };
        let tip = |x: f64| smooth((x - (l - ell)) / ell);
        let qa = self.to_body(a);
        let qb = self.to_body(b);
        if sa != 0 || sb != 0 {
            // One end a ghost of side s, the other fluid (ghost–ghost pairs are never summed).
            let (qf, s) = if sa != 0 { (qb, sa) } else { (qa, sb) };
            if qf.x < x0 {
                return if self.crosses(a, b, sa, sb, t) { 1.0 } else { 0.0 };
            }
            let r = tip(qf.x);
            let g = qf.y - self.midline(qf.x.min(l), t);
            return if g * s as f64 > 0.0 {
                r
            } else {
                smooth(g.abs() / eps).max(r)
            };
        }
        // Fluid–fluid: where, if anywhere in [x_cut, L], the segment crosses the midline.
        if self.beyond_midline(qa, qb) {
            return 0.0;
        }
        let dq = qb - qa;
        let Some((t0, t1)) = clip(qa, dq, x0, l, l) else {
            return 0.0;
        };
        let g_at = |tt: f64| {
            let p = qa + dq * tt;
            p.y - self.midline(p.x, t)
        };
        let (g0, g1) = (g_at(t0), g_at(t1));
        if g0 * g1 >= 0.0 {
            return 0.0;
        }
        let xc = qa.x + dq.x * (t0 + (t1 - t0) * g0 / (g0 - g1));
        let end = |q: V2| {
            if q.x < x0 || q.x > l {
                1.0
            } else {
                smooth((q.y - self.midline(q.x, t)).abs() / eps)
            }
        };
        (1.0 - tip(xc)) * end(qa) * end(qb)
    }

    /// Whether two body-frame points lie on the same side of every midline the body can take,
    /// beyond its largest deflection |h| ≤ h_max (a1, a2 ≤ 1; with a margin far above rounding):
    /// then the segment between them cannot cross it, and `crosses` and `cut_strength` need no
    /// midline evaluation (the same answer, without the two sines).
    #[inline]
    fn beyond_midline(&self, qa: V2, qb: V2) -> bool {
        let bound = self.undulation.map_or(0.0, |u| u.h_max) * (1.0 + 1e-9) + f64::MIN_POSITIVE;
        qa.y.min(qb.y) > bound || qa.y.max(qb.y) < -bound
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

/// The parameters [t0, t1] ⊆ [0, 1] of the part of the body-frame segment qa + t dq with
/// x0 ≤ x ≤ x1, or None if it has none (a segment along y, |dq.x| < 10⁻¹⁴ l, is all in or out).
#[inline]
fn clip(qa: V2, dq: V2, x0: f64, x1: f64, l: f64) -> Option<(f64, f64)> {
    if dq.x.abs() < 1e-14 * l {
        return (qa.x >= x0 && qa.x <= x1).then_some((0.0, 1.0));
    }
    let ta = (x0 - qa.x) / dq.x;
    let tb = (x1 - qa.x) / dq.x;
    let (lo, hi) = if ta < tb { (ta, tb) } else { (tb, ta) };
    let (t0, t1) = (0.0f64.max(lo), 1.0f64.min(hi));
    (t0 <= t1).then_some((t0, t1))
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
        pts.extend(column(s, (2.0 * half(s) / dx).round() as usize, dx));
    }
    pts
}

/// The k material points (s, n) of one fill column at s: spaced Δx and centred on the midline.
pub(crate) fn column(s: f64, k: usize, dx: f64) -> impl Iterator<Item = (f64, f64)> {
    (0..k).map(move |j| (s, (j as f64 - 0.5 * (k as f64 - 1.0)) * dx))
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
    /// The weight in [0, 1] of the pair (i at xi, j at xj) in every pair sum: the product over
    /// the bodies of 1 − `Body::cut_strength` (0: cut). With a fade the ends are taken in index
    /// order, so both particles of a pair compute it from the same two points.
    #[inline]
    pub fn weight(&self, i: usize, j: usize, xi: V2, xj: V2) -> f64 {
        let mut m = self.mask[i] & self.mask[j];
        let mut w = 1.0;
        while m != 0 {
            let b = m.trailing_zeros() as usize;
            m &= m - 1;
            let body = &self.bodies[b];
            if body.x_cut < body.length {
                // The sharp cut takes the ends as each particle sees them.
                let c = if i < j || body.fade <= 0.0 {
                    body.cut_strength(xi, xj, body.side_of(i), body.side_of(j), self.t)
                } else {
                    body.cut_strength(xj, xi, body.side_of(j), body.side_of(i), self.t)
                };
                w *= 1.0 - c;
                if w == 0.0 {
                    return 0.0;
                }
            }
        }
        w
    }
}
