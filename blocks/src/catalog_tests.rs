//! Every block kind declares each parameter and port once, with unit and meaning.

use servoscope_engine::ParamValue;

/// Options that add ports or parameters to a kind, so their declarations are checked too.
const VARIANTS: &[(&str, &str, f64)] = &[
    ("integrator", "reset_input", 1.0),
    ("sensor", "tau", 0.01),
    ("force_motor", "ke", 0.5),
    ("torque_source", "input", 1.0),
    ("transport_delay", "delay", 1e-3),
];

/// SI symbols a declared unit may be written with (`s^k` for polynomial coefficients,
/// `0/1` for flags).
const SYMBOLS: &[&str] = &[
    "m", "s", "Pa", "N", "kg", "rad", "V", "A", "Hz", "Ohm", "H", "k",
];

fn known_unit(unit: &str) -> bool {
    unit.split(|c: char| !c.is_ascii_alphabetic())
        .filter(|t| !t.is_empty())
        .all(|t| SYMBOLS.contains(&t))
}

#[test]
fn every_kind_declares_unit_and_description_for_every_parameter_and_port() {
    let reg = crate::registry();
    let mut checked = 0;
    let builds = reg.kinds().flat_map(|k| {
        let variants = VARIANTS
            .iter()
            .filter(move |v| v.0 == k.name)
            .map(|v| vec![(v.1, ParamValue::Number(v.2))]);
        std::iter::once((k, Vec::new())).chain(variants.map(move |v| (k, v)))
    });
    for (kind, params) in builds {
        let values = params
            .iter()
            .map(|(n, v)| (n.to_string(), v.clone()))
            .collect();
        let (built, uses) = reg
            .describe(kind.name, &values)
            .unwrap()
            .unwrap_or_else(|e| panic!("{}: {}", kind.name, e.message));
        for u in &uses {
            let what = format!("{}.{}", kind.name, u.name);
            assert!(
                !u.description.trim().is_empty(),
                "{what} has no description"
            );
            match u.default {
                ParamValue::Text(_) => assert!(u.unit.is_empty(), "{what}: text has no unit"),
                _ => assert!(
                    !u.unit.is_empty() && known_unit(&u.unit),
                    "{what}: unit '{}'",
                    u.unit
                ),
            }
        }
        for p in built.spec.inputs.iter().chain(&built.spec.outputs) {
            let what = format!("{} port {}", kind.name, p.name);
            assert!(
                !p.description.trim().is_empty(),
                "{what} has no description"
            );
        }
        checked += 1;
    }
    assert!(checked >= reg.kinds().count() + VARIANTS.len());
}

#[test]
fn a_misspelt_unit_is_caught() {
    assert!(known_unit("m^3/(s Pa)") && known_unit("N m s/rad") && known_unit("0/1"));
    assert!(!known_unit("m^3/(s bar)") && !known_unit("Nm"));
}
