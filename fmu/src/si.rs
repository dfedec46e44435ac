//! SI unit expressions as written in models ("kg/m^3", "N s/m", "m^3/s") reduced to the
//! exponents of the SI base units that FMI's `BaseUnit` element carries.

/// Exponents of kg, m, s, A, K, mol, cd and rad (FMI's base units, in its order).
pub type Exponents = [i32; 8];

pub const BASE_NAMES: [&str; 8] = ["kg", "m", "s", "A", "K", "mol", "cd", "rad"];

/// The exponents of an SI unit expression: factors separated by blanks, `*` or `.`,
/// each `symbol` or `symbol^n`; everything after a `/` is in the denominator. `None`
/// for a symbol that is not an SI unit (the unit then has no base-unit mapping).
pub fn exponents(unit: &str) -> Option<Exponents> {
    let (num, den) = match unit.split_once('/') {
        Some((n, d)) => (n, d),
        None => (unit, ""),
    };
    let mut e = [0; 8];
    for (part, sign) in [(num, 1), (den, -1)] {
        for factor in part.split([' ', '*', '.']).filter(|f| !f.is_empty()) {
            let (symbol, power) = match factor.split_once('^') {
                Some((s, p)) => (s, p.parse::<i32>().ok()?),
                None => (factor, 1),
            };
            let base = symbol_exponents(symbol)?;
            for i in 0..8 {
                e[i] += sign * power * base[i];
            }
        }
    }
    Some(e)
}

fn symbol_exponents(symbol: &str) -> Option<Exponents> {
    //                       kg  m   s   A  K mol cd rad
    Some(match symbol {
        "1" | "-" => [0, 0, 0, 0, 0, 0, 0, 0],
        "kg" => [1, 0, 0, 0, 0, 0, 0, 0],
        "m" => [0, 1, 0, 0, 0, 0, 0, 0],
        "s" => [0, 0, 1, 0, 0, 0, 0, 0],
        "A" => [0, 0, 0, 1, 0, 0, 0, 0],
        "K" => [0, 0, 0, 0, 1, 0, 0, 0],
        "mol" => [0, 0, 0, 0, 0, 1, 0, 0],
        "cd" => [0, 0, 0, 0, 0, 0, 1, 0],
        "rad" => [0, 0, 0, 0, 0, 0, 0, 1],
        "Hz" => [0, 0, -1, 0, 0, 0, 0, 0],
        "N" => [1, 1, -2, 0, 0, 0, 0, 0],
        "Pa" => [1, -1, -2, 0, 0, 0, 0, 0],
        "J" => [1, 2, -2, 0, 0, 0, 0, 0],
        "W" => [1, 2, -3, 0, 0, 0, 0, 0],
        "C" => [0, 0, 1, 1, 0, 0, 0, 0],
        "V" => [1, 2, -3, -1, 0, 0, 0, 0],
        "Ohm" => [1, 2, -3, -2, 0, 0, 0, 0],
        "H" => [1, 2, -2, -2, 0, 0, 0, 0],
        "Wb" => [1, 2, -2, -1, 0, 0, 0, 0],
        "T" => [1, 0, -2, -1, 0, 0, 0, 0],
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::exponents;

    #[test]
    fn reduces_compound_units_to_base_exponents() {
        assert_eq!(exponents("Pa"), Some([1, -1, -2, 0, 0, 0, 0, 0]));
        assert_eq!(exponents("kg/m^3"), Some([1, -3, 0, 0, 0, 0, 0, 0]));
        assert_eq!(exponents("N s/m"), Some([1, 0, -1, 0, 0, 0, 0, 0]));
        assert_eq!(exponents("m^3/s"), Some([0, 3, -1, 0, 0, 0, 0, 0]));
        assert_eq!(exponents("V/m"), Some([1, 1, -3, -1, 0, 0, 0, 0]));
        assert_eq!(exponents("N m"), exponents("J"));
        assert_eq!(exponents("1"), Some([0; 8]));
        assert_eq!(exponents("psi"), None);
        assert_eq!(exponents("m^x"), None);
    }
}
