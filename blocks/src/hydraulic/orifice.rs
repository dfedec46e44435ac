//! Sharp-edged orifice: the one flow law shared by every metering edge of the library.

use servoscope_engine::{
    Block, BlockKind, BlockSpec, Built, Io, ParamError, ParamResult, Params, Quantity,
};

/// Regularised turbulent orifice law with flow coefficient `k = Cd A sqrt(2/rho)`:
///
/// `q = k dp / (dp^2 + dp_tr^2)^(1/4)`  (docs/reference_actuator.md, exactly this form)
///
/// For `|dp| >> dp_tr` this is Bernoulli, `q = k sign(dp) sqrt(|dp|)`; near `dp = 0` it
/// is linear with slope `k / sqrt(dp_tr)`, so it is smooth for a stiff solver.
#[inline]
pub fn turbulent_flow(k: f64, dp: f64, dp_tr: f64) -> f64 {
    k * dp / (dp * dp + dp_tr * dp_tr).sqrt().sqrt()
}

/// Solves the Reynolds-dependent orifice law (docs/effects.md `laminar_orifice`, Di Rito
/// eqs. 4-10) for the flow magnitude:
///
/// `Q = tanh(sqrt(Re/Re_t)) Q_T`,  `Re = c_re |Q|`
///
/// where `Q_T` is the turbulent flow (same Cd, area and dp) and `c_re` the Reynolds
/// number per unit flow. With `u = sqrt(c_re |Q| / Re_t)` this is one equation in one
/// parameter, `f(u) = u^2 - a tanh(u) = 0` with `a = c_re |Q_T| / Re_t`, and
/// `|Q| = u^2 Re_t / c_re`. Its limits are closed forms: `u = a - a^3/3` (laminar,
/// `a < 1e-5`) and `u = sqrt(a)` (turbulent, `tanh(sqrt a) = 1` in f64). Between them
/// `u(a)` is read from a table of the root and its slope, 128 nodes per octave of `a`,
/// by cubic Hermite interpolation (continuous slope, relative accuracy about 1e-11;
/// no exp per evaluation). Returns the signed flow.
pub fn reynolds_flow(q_turb: f64, c_re: f64, re_t: f64) -> f64 {
    let qt = q_turb.abs();
    if qt == 0.0 || !qt.is_finite() {
        return if qt.is_finite() { 0.0 } else { q_turb };
    }
    let a = c_re * qt / re_t;
    let u = if a < LAMINAR_A {
        a * (1.0 - a * a / 3.0)
    } else if a > TANH_ONE * TANH_ONE {
        a.sqrt()
    } else {
        ReynoldsTable::get().root(a)
    };
    (u * u * (re_t / c_re)).min(qt).copysign(q_turb)
}

/// Below this `a` the laminar series of [`reynolds_flow`] is exact in f64.
const LAMINAR_A: f64 = 1e-5;

/// The root `u(a)` of `u^2 = a tanh(u)` and its slope `du/da` at nodes spaced evenly
/// within each octave of `a` (the top mantissa bits of `a` index them).
struct ReynoldsTable {
    first_key: u64,
    u: Vec<f64>,
    slope: Vec<f64>,
}

impl ReynoldsTable {
    /// Mantissa bits that index the nodes: 2^7 = 128 nodes per octave.
    const BITS: u32 = 7;
    const SHIFT: u32 = 52 - Self::BITS;

    fn get() -> &'static ReynoldsTable {
        static TABLE: std::sync::OnceLock<ReynoldsTable> = std::sync::OnceLock::new();
        TABLE.get_or_init(Self::build)
    }

    fn node(key: u64) -> f64 {
        f64::from_bits(key << Self::SHIFT)
    }

    fn build() -> ReynoldsTable {
        let first_key = LAMINAR_A.to_bits() >> Self::SHIFT;
        let last_key = (TANH_ONE * TANH_ONE).to_bits() >> Self::SHIFT;
        let (mut u, mut slope) = (Vec::new(), Vec::new());
        for key in first_key..=last_key + 1 {
            let a = Self::node(key);
            let r = reynolds_root(a);
            let th = r.tanh();
            // Implicit differentiation of u^2 = a tanh(u).
            slope.push(th / (2.0 * r - a * (1.0 - th * th)));
            u.push(r);
        }
        ReynoldsTable {
            first_key,
            u,
            slope,
        }
    }

    /// `u(a)` for `LAMINAR_A <= a <= TANH_ONE^2`.
    #[inline]
    fn root(&self, a: f64) -> f64 {
        let key = a.to_bits() >> Self::SHIFT;
        let i = ((key - self.first_key) as usize).min(self.u.len() - 2);
        let (a0, a1) = (Self::node(key), Self::node(key + 1));
        let h = a1 - a0;
        let s = (a - a0) / h;
        let (s2, s3) = (s * s, s * s * s);
        (2.0 * s3 - 3.0 * s2 + 1.0) * self.u[i]
            + (s3 - 2.0 * s2 + s) * h * self.slope[i]
            + (3.0 * s2 - 2.0 * s3) * self.u[i + 1]
            + (s3 - s2) * h * self.slope[i + 1]
    }
}

/// The positive root of `u^2 = a tanh(u)` for moderate `a` (the nodes of
/// [`ReynoldsTable`]): `f` is convex on `u > 0` with one positive root; one fixed-point
/// step from `min(sqrt a, a)` lands within about 10 % above it, and Halley steps
/// (cubic) finish in two or three iterations, kept inside the bracket `[0, u0]`
/// (bisection otherwise). Relative accuracy about 1e-12.
fn reynolds_root(a: f64) -> f64 {
    let (mut lo, mut hi) = (0.0_f64, a.sqrt().min(a));
    let mut u = (a * tanh_fast(hi)).sqrt();
    for _ in 0..50 {
        let th = tanh_fast(u);
        let sech2 = 1.0 - th * th;
        let f = u * u - a * th;
        if f > 0.0 {
            hi = u;
        } else {
            lo = u;
        }
        let df = 2.0 * u - a * sech2;
        let d2f = 2.0 + 2.0 * a * th * sech2;
        let step = 2.0 * f * df / (2.0 * df * df - f * d2f);
        let next = u - step;
        let (next, done) = if next >= lo && next <= hi {
            // A cubic step this small leaves an error far below round-off.
            (next, step.abs() <= 1e-5 * u)
        } else {
            (0.5 * (lo + hi), hi - lo <= 1e-14 * hi)
        };
        u = next;
        if done {
            break;
        }
    }
    u
}

/// Above this `tanh(x) == 1` in f64.
const TANH_ONE: f64 = 19.1;

/// How the discharge coefficient behaves.
/// tanh for x >= 0 through one `exp` (about three times cheaper than libm's tanh,
/// which dominated the Reynolds-dependent valve): series below 1e-4, exactly 1 above 19.1.
#[inline]
fn tanh_fast(x: f64) -> f64 {
    if x < 1e-4 {
        x * (1.0 - x * x / 3.0)
    } else if x > TANH_ONE {
        1.0
    } else {
        1.0 - 2.0 / ((2.0 * x).exp() + 1.0)
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Law {
    /// Constant Cd, regularised turbulent law.
    Turbulent,
    /// `q = k_lam dp` (area and Cd ignored).
    Laminar { k_lam: f64 },
    /// `Cd(Re) = Cd tanh(sqrt(Re/Re_t))`, `Re = re_per_flow |q|`, solved implicitly.
    Reynolds { re_t: f64, re_per_flow: f64 },
}

/// A metering edge: discharge coefficient, density, regularisation and law. Every
/// block with an orifice calls [`OrificeLaw::flow`], so they all share this code.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrificeLaw {
    pub cd: f64,
    pub rho: f64,
    pub dp_tr: f64,
    pub law: Law,
    /// `sqrt(2/rho)`, cached.
    sqrt_2_rho: f64,
}

impl OrificeLaw {
    pub fn new(cd: f64, rho: f64, dp_tr: f64, law: Law) -> Self {
        OrificeLaw {
            cd,
            rho,
            dp_tr,
            law,
            sqrt_2_rho: (2.0 / rho).sqrt(),
        }
    }

    /// Turbulent flow coefficient `Cd A sqrt(2/rho)` of an opening of area `area`.
    #[inline]
    pub fn k(&self, area: f64) -> f64 {
        self.cd * area * self.sqrt_2_rho
    }

    /// Flow through an opening of `area` (m^2) for the pressure drop `dp` (Pa), positive
    /// from the high to the low side of `dp`.
    #[inline]
    pub fn flow(&self, area: f64, dp: f64) -> f64 {
        match self.law {
            Law::Turbulent => turbulent_flow(self.k(area), dp, self.dp_tr),
            Law::Laminar { k_lam } => k_lam * dp,
            Law::Reynolds { re_t, re_per_flow } => {
                if area <= 0.0 {
                    return 0.0;
                }
                reynolds_flow(
                    turbulent_flow(self.k(area), dp, self.dp_tr),
                    re_per_flow,
                    re_t,
                )
            }
        }
    }
}

/// Reads the common `cd`, `rho`, `dp_tr` parameters of a metering edge.
pub(crate) fn edge_params(p: &Params) -> ParamResult<(f64, f64, f64)> {
    let cd = p.positive("cd", 0.67, "1", "discharge coefficient")?;
    let rho = p.positive("rho", 850.0, "kg/m^3", "oil density")?;
    let dp_tr = p.positive(
        "dp_tr",
        1e3,
        "Pa",
        "pressure drop where the law turns from laminar to turbulent",
    )?;
    Ok((cd, rho, dp_tr))
}

/// Fixed sharp-edged orifice between two pressures.
///
/// Equations (dp = p1 - p2):
/// - `law = "turbulent"`: `q = Cd A sqrt(2/rho) dp / (dp^2 + dp_tr^2)^(1/4)`
///   (docs/reference_actuator.md; Hussain thesis, sharp-edged orifice).
/// - `law = "laminar"`: `q = k_lam dp` (default `k_lam` = the small-dp slope of the
///   turbulent law, `Cd A sqrt(2/rho) / sqrt(dp_tr)`).
/// - `law = "reynolds"`: `Cd(Re) = Cd tanh(sqrt(Re/re_t))`, `Re = rho |q| d_h / (mu A)`,
///   `d_h` default `sqrt(4A/pi)` (docs/effects.md `laminar_orifice`, Di Rito et al.); the
///   implicit equation is solved by [`reynolds_flow`].
pub struct Orifice {
    law: OrificeLaw,
    area: f64,
}

impl Block for Orifice {
    fn outputs(&self, io: &Io, y: &mut [f64]) {
        let (p1, p2) = (io.u[0], io.u[1]);
        y[0] = self.law.flow(self.area, p1 - p2);
    }
}

fn build(p: &Params) -> ParamResult<Built> {
    let (cd, rho, dp_tr) = edge_params(p)?;
    let area = p.positive("area", 1e-6, "m^2", "opening area")?;
    let law = p.choice(
        "law",
        "turbulent",
        &["turbulent", "laminar", "reynolds"],
        "flow law: turbulent, laminar or Reynolds-dependent Cd",
    )?;
    let k_lam = p.non_negative(
        "k_lam",
        cd * area * (2.0 / rho).sqrt() / dp_tr.sqrt(),
        "m^3/(s Pa)",
        "laminar coefficient (law = laminar; default: the turbulent law's slope at dp = 0)",
    )?;
    let re_t = p.positive(
        "re_t",
        1000.0,
        "1",
        "transition Reynolds number (law = reynolds)",
    )?;
    let mu = p.positive("mu", 0.0128, "Pa s", "dynamic viscosity (law = reynolds)")?;
    let d_h = p.positive(
        "d_h",
        (4.0 * area / std::f64::consts::PI).sqrt(),
        "m",
        "hydraulic diameter (law = reynolds; default: that of a round opening)",
    )?;
    let law = match law.as_str() {
        "turbulent" => Law::Turbulent,
        "laminar" => Law::Laminar { k_lam },
        "reynolds" => Law::Reynolds {
            re_t,
            re_per_flow: rho * d_h / (mu * area),
        },
        _ => return Err(ParamError::new("law", "unknown law")),
    };
    let spec = BlockSpec::new()
        .input("p1", Quantity::Pressure, "pressure on side 1")
        .input("p2", Quantity::Pressure, "pressure on side 2")
        .output("q", Quantity::Flow, "flow from side 1 to side 2");
    Ok(Built::new(
        spec,
        Orifice {
            law: OrificeLaw::new(cd, rho, dp_tr, law),
            area,
        },
    ))
}

pub const ORIFICE: BlockKind = BlockKind {
    name: "orifice",
    category: "hydraulic",
    summary: "Sharp-edged orifice q(p1 - p2): turbulent, laminar or Reynolds-dependent Cd",
    build,
};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::{build as tk_build, Harness};
    use servoscope_engine::ParamValue;

    fn q(params: &[(&str, ParamValue)], p1: f64, p2: f64) -> f64 {
        let h = Harness::new(tk_build(&ORIFICE, params).unwrap());
        h.outputs(&[p1, p2])[0]
    }

    #[test]
    fn defaults_build() {
        let b = tk_build(&ORIFICE, &[]).unwrap();
        assert_eq!(b.spec.inputs.len(), 2);
        assert!(b.spec.inputs.iter().all(|p| p.direct));
    }

    #[test]
    fn turbulent_matches_bernoulli_for_large_dp() {
        for dp in [1e5, 1e6, 5e6] {
            let got = q(&[], dp, 0.0);
            let want = 0.67 * 1e-6 * (2.0 * dp / 850.0).sqrt();
            assert!((got - want).abs() < 1e-4 * want, "dp {dp}: {got} vs {want}");
            // Antisymmetric.
            assert!((q(&[], 0.0, dp) + got).abs() < 1e-18);
        }
        // Regularised: finite slope through zero.
        let s = q(&[], 1.0, 0.0) / 1.0;
        let want = 0.67 * 1e-6 * (2.0_f64 / 850.0).sqrt() / 1e3_f64.sqrt();
        assert!((s - want).abs() < 1e-3 * want);
    }

    #[test]
    fn laminar_is_linear() {
        let p = [
            ("law", ParamValue::Text("laminar".into())),
            ("k_lam", 2e-11.into()),
        ];
        assert!((q(&p, 3e5, 1e5) - 2e-11 * 2e5).abs() < 1e-20);
    }

    #[test]
    fn reynolds_turbulent_limit() {
        // Tiny re_t: Re/re_t huge, tanh -> 1, back to the turbulent law.
        let p = [
            ("law", ParamValue::Text("reynolds".into())),
            ("re_t", 1e-3.into()),
        ];
        for dp in [1e5, 1e6] {
            let got = q(&p, dp, 0.0);
            let want = q(&[], dp, 0.0);
            assert!((got - want).abs() < 1e-6 * want, "{got} vs {want}");
        }
    }

    #[test]
    fn reynolds_laminar_limit_is_proportional_to_dp() {
        // Huge re_t: Re/re_t small, q = Q_T^2 c_re / re_t, proportional to dp (dp >> dp_tr).
        let p = [
            ("law", ParamValue::Text("reynolds".into())),
            ("re_t", 1e6.into()),
        ];
        let q1 = q(&p, 1e5, 0.0);
        let q2 = q(&p, 2e5, 0.0);
        let q4 = q(&p, 4e5, 0.0);
        assert!((q2 / q1 - 2.0).abs() < 0.01, "ratio {}", q2 / q1);
        assert!((q4 / q1 - 4.0).abs() < 0.03, "ratio {}", q4 / q1);
        // Well below turbulent, and the analytic small-Re value.
        let qt = q(&[], 1e5, 0.0);
        let d_h = (4.0e-6 / std::f64::consts::PI).sqrt();
        let c_re = 850.0 * d_h / (0.0128 * 1e-6);
        let want = qt * qt * c_re / 1e6;
        assert!(q1 < 0.1 * qt);
        assert!((q1 - want).abs() < 0.01 * want, "{q1} vs {want}");
        // Sign follows dp.
        assert!((q(&p, 0.0, 1e5) + q1).abs() < 1e-20);
    }

    #[test]
    fn reynolds_solution_satisfies_the_implicit_equation() {
        let c_re = 7.5e7;
        for &(qt, re_t) in &[
            (1e-4, 1000.0),
            (1e-7, 1000.0),
            (3e-5, 10.0),
            (1e-12, 5000.0),
            (-2e-5, 300.0),
        ] {
            let qs: f64 = reynolds_flow(qt, c_re, re_t);
            let re = c_re * qs.abs();
            let rhs = (re / re_t).sqrt().tanh() * qt;
            assert!((qs - rhs).abs() <= 1e-10 * qt.abs(), "{qs} vs {rhs}");
            assert!(qs.abs() <= qt.abs() && qs * qt >= 0.0);
        }
        assert_eq!(reynolds_flow(0.0, c_re, 1000.0), 0.0);
    }

    #[test]
    fn reynolds_solution_is_accurate_across_the_transition() {
        // Against bisection on the implicit equation in libm's tanh, over 20 decades of a.
        for k in 0..=400 {
            let a = 10f64.powf(-10.0 + 20.0 * k as f64 / 400.0);
            let (mut lo, mut hi) = (0.0_f64, a.sqrt().min(a));
            for _ in 0..200 {
                let m = 0.5 * (lo + hi);
                if m * m > a * m.tanh() {
                    hi = m;
                } else {
                    lo = m;
                }
            }
            let want = 0.5 * (lo + hi);
            // reynolds_flow with c_re = re_t = 1 returns u^2 for Q_T = a.
            let got = reynolds_flow(a, 1.0, 1.0).sqrt();
            assert!(
                (got - want).abs() <= 1e-11 * want,
                "a = {a:e}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn rejects_bad_area() {
        assert!(tk_build(&ORIFICE, &[("area", 0.0.into())]).is_err());
        assert!(tk_build(&ORIFICE, &[("law", ParamValue::Text("turbulant".into()))]).is_err());
    }
}
