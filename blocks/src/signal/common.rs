//! Helpers shared by the signal, control, source, sensor and electrical blocks:
//! quantity parameters, optional limits, interpolation and a tiny deterministic RNG.

use servoscope_engine::{ParamError, ParamResult, Params, Quantity};

/// Every quantity name, in the engine's order (for `choice` and error messages).
pub fn quantity_names() -> [&'static str; 16] {
    Quantity::ALL.map(|q| q.name())
}

/// Reads a quantity-name parameter (`"position"`, `"signal"`, ...). An unknown name gives
/// a [`ParamError`] listing the valid names.
pub fn quantity(
    p: &Params,
    name: &str,
    default: &str,
    description: &'static str,
) -> ParamResult<Quantity> {
    let names = quantity_names();
    let v = p.choice(name, default, &names, description)?;
    Quantity::from_name(&v).ok_or_else(|| {
        ParamError::new(
            name,
            format!("unknown quantity '{v}'; valid: {}", names.join(", ")),
        )
    })
}

/// Reads `quantity` (input, default `default`) and `out` (output, default = input).
pub fn in_out(p: &Params, default: &str) -> ParamResult<(Quantity, Quantity)> {
    let q = quantity(p, "quantity", default, "quantity of the input")?;
    let out = quantity(
        p,
        "out",
        q.name(),
        "quantity of the output (default: the input's)",
    )?;
    Ok((q, out))
}

/// The unit of a factor that turns `den` into `num` (a gain's `k`): `"1"` for the same
/// quantity, otherwise `num/den` in SI symbols.
pub fn ratio_unit(num: Quantity, den: Quantity) -> String {
    let group = |u: &str| {
        if u.contains([' ', '/']) {
            format!("({u})")
        } else {
            u.to_string()
        }
    };
    match (num.si_unit(), den.si_unit()) {
        _ if num == den => "1".into(),
        (n, "1") => n.into(),
        (n, d) => format!("{}/{}", group(n), group(d)),
    }
}

/// A lower/upper limit pair in `unit`, unlimited by default. The defaults are shown as
/// `-/+f64::MAX` (parameters must be finite) and mean "no limit".
pub fn limits(
    p: &Params,
    (lo, lo_about): (&str, &'static str),
    (hi, hi_about): (&str, &'static str),
    unit: &'static str,
) -> ParamResult<(f64, f64)> {
    let l = unbounded(p.number(lo, -f64::MAX, unit, lo_about)?);
    let h = unbounded(p.number(hi, f64::MAX, unit, hi_about)?);
    if l > h {
        return Err(ParamError::new(
            lo,
            format!("must be <= {hi} ({h}), got {l}"),
        ));
    }
    Ok((l, h))
}

/// Maps +-f64::MAX (the "no limit" default) to +-infinity.
pub fn unbounded(v: f64) -> f64 {
    if v >= f64::MAX {
        f64::INFINITY
    } else if v <= -f64::MAX {
        f64::NEG_INFINITY
    } else {
        v
    }
}

/// A strictly increasing list of breakpoints, at least `min_len` long.
pub fn increasing(
    p: &Params,
    name: &str,
    default: &[f64],
    min_len: usize,
    (unit, description): (&'static str, &'static str),
) -> ParamResult<Vec<f64>> {
    let v = p.list(name, default, unit, description)?;
    if v.len() < min_len {
        return Err(ParamError::new(
            name,
            format!("needs at least {min_len} entries, got {}", v.len()),
        ));
    }
    if let Some(i) = (1..v.len()).find(|&i| v[i] <= v[i - 1] || !v[i].is_finite()) {
        return Err(ParamError::new(
            name,
            format!(
                "must be strictly increasing, but entry {i} ({}) is not above entry {} ({})",
                v[i],
                i - 1,
                v[i - 1]
            ),
        ));
    }
    Ok(v)
}

/// Linear interpolation in a table with non-decreasing `xs` (equal neighbours make a
/// jump), held at both ends. `xs` and `ys` have the same, non-zero length.
#[inline]
pub fn interp1(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let n = xs.len();
    if n == 0 {
        return 0.0;
    }
    let i = xs.partition_point(|&v| v <= x);
    if i == 0 {
        ys[0]
    } else if i >= n {
        ys[n - 1]
    } else {
        let (x0, x1) = (xs[i - 1], xs[i]);
        let s = (x - x0) / (x1 - x0);
        ys[i - 1] + s * (ys[i] - ys[i - 1])
    }
}

/// Index `i` and fraction `s` such that `x` lies between `xs[i]` and `xs[i+1]`
/// (clamped at the ends), for a strictly increasing `xs` of length >= 2.
#[inline]
pub fn bracket(xs: &[f64], x: f64) -> (usize, f64) {
    let n = xs.len();
    if n < 2 {
        return (0, 0.0);
    }
    if x <= xs[0] {
        return (0, 0.0);
    }
    if x >= xs[n - 1] {
        return (n - 2, 1.0);
    }
    let i = xs.partition_point(|&v| v <= x).clamp(1, n - 1) - 1;
    (i, (x - xs[i]) / (xs[i + 1] - xs[i]))
}

/// SplitMix64 (Steele, Lea, Flood 2014): a tiny, well-mixed 64-bit generator.
#[derive(Clone, Debug)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        mix64(self.0)
    }
    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// The SplitMix64 output function: a bijective 64-bit mixer.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A standard normal number that depends only on `(seed, k)`: counter-based, so a
/// block can draw the `k`-th sample of a sampled-and-held noise without any state.
#[inline]
pub fn gaussian_at(seed: u64, k: u64) -> f64 {
    let base = mix64(seed ^ 0xD1B5_4A32_D192_ED03)
        .wrapping_add(k.wrapping_mul(2).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let h1 = mix64(base);
    let h2 = mix64(base.wrapping_add(0x9E37_79B9_7F4A_7C15));
    let scale = 1.0 / (1u64 << 53) as f64;
    let u1 = ((h1 >> 11) as f64 + 1.0) * scale; // (0, 1]
    let u2 = (h2 >> 11) as f64 * scale;
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Reads a seed parameter (a whole number >= 0).
pub fn seed(p: &Params, name: &str, default: usize) -> ParamResult<u64> {
    Ok(p.count(name, default, 0, "seed of the random generator")? as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_is_linear_and_held_at_the_ends() {
        let xs = [0.0, 1.0, 1.0, 2.0];
        let ys = [0.0, 1.0, 3.0, 5.0];
        assert_eq!(interp1(&xs, &ys, -1.0), 0.0);
        assert_eq!(interp1(&xs, &ys, 0.5), 0.5);
        assert_eq!(interp1(&xs, &ys, 1.0), 3.0);
        assert_eq!(interp1(&xs, &ys, 1.5), 4.0);
        assert_eq!(interp1(&xs, &ys, 9.0), 5.0);
        let (i, s) = bracket(&[0.0, 1.0, 3.0], 2.0);
        assert_eq!((i, s), (1, 0.5));
    }

    #[test]
    fn counter_based_gaussian_has_unit_variance() {
        let n = 20000;
        let v: Vec<f64> = (0..n).map(|k| gaussian_at(7, k)).collect();
        let mean = v.iter().sum::<f64>() / n as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "var {var}");
        assert_eq!(gaussian_at(7, 3), gaussian_at(7, 3));
        assert_ne!(gaussian_at(7, 3), gaussian_at(8, 3));
    }
}
