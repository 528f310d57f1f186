//! The numeric types every layer shares: 2-D vectors and matrices, and `F4`, four lanes of f64
//! operated on lane by lane (the pair loops' partial sums).

/// 2-D vector (m, m/s, …).
pub type V2 = nalgebra::Vector2<f64>;
/// 2×2 matrix.
pub type M2 = nalgebra::Matrix2<f64>;

/// Lanes of one `F4`.
pub const LANES: usize = 4;

/// Sum the lanes of a partial sum in a fixed order.
#[inline(always)]
pub fn total(a: &[f64; LANES]) -> f64 {
    (a[0] + a[1]) + (a[2] + a[3])
}

/// `LANES` values operated on lane by lane: written as plain per-lane arithmetic, which the
/// compiler maps onto one SIMD register (AVX2) or two (SSE2). The pair loops keep their partial
/// sums in these.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub struct F4(pub [f64; LANES]);

impl F4 {
    #[inline(always)]
    pub fn splat(v: f64) -> Self {
        F4([v; LANES])
    }

    #[inline(always)]
    pub fn sqrt(self) -> Self {
        F4(self.0.map(f64::sqrt))
    }

    /// max(x, 0) per lane.
    #[inline(always)]
    pub fn max0(self) -> Self {
        F4(self.0.map(|v| v.max(0.0)))
    }

    /// The lanes added in a fixed order.
    #[inline(always)]
    pub fn sum(self) -> f64 {
        total(&self.0)
    }
}

macro_rules! f4_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl std::ops::$tr for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                F4([self.0[0] $op o.0[0], self.0[1] $op o.0[1], self.0[2] $op o.0[2], self.0[3] $op o.0[3]])
            }
        }
        impl std::ops::$tr<f64> for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: f64) -> F4 {
                F4([self.0[0] $op o, self.0[1] $op o, self.0[2] $op o, self.0[3] $op o])
            }
        }
    };
}
f4_op!(Add, add, +);
f4_op!(Sub, sub, -);
f4_op!(Mul, mul, *);
f4_op!(Div, div, /);

impl std::ops::AddAssign for F4 {
    #[inline(always)]
    fn add_assign(&mut self, o: F4) {
        *self = *self + o;
    }
}

impl std::ops::Neg for F4 {
    type Output = F4;
    #[inline(always)]
    fn neg(self) -> F4 {
        F4(self.0.map(|v| -v))
    }
}

/// The arithmetic a pair term is written in, once: for one pair (`f64`, the ghost and body
/// paths and the tests' pairwise sums) or for four at a time (`F4`, the fused passes). Each
/// operation is the same IEEE operation lane by lane, so both give the same bits per pair.
pub trait Lanes:
    Copy
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
    + std::ops::Neg<Output = Self>
    + std::ops::Add<f64, Output = Self>
    + std::ops::Sub<f64, Output = Self>
    + std::ops::Mul<f64, Output = Self>
{
    /// x^n, lane by lane.
    fn powi(self, n: i32) -> Self;
}

impl Lanes for f64 {
    #[inline(always)]
    fn powi(self, n: i32) -> f64 {
        f64::powi(self, n)
    }
}

impl Lanes for F4 {
    #[inline(always)]
    fn powi(self, n: i32) -> F4 {
        F4(self.0.map(|x| x.powi(n)))
    }
}
