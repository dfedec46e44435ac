//! Checks over every kind of the signal/control/source/sensor/electrical modules:
//! each builds with no parameters, evaluates to finite numbers, and the kinds other
//! code depends on keep their exact interfaces.

use crate::testkit::{self, Harness};
use servoscope_engine::{ParamValue, Quantity};

const MINE: [&str; 5] = ["sources", "signal", "control", "electrical", "sensors"];

#[test]
fn every_kind_builds_with_defaults_and_evaluates_finitely() {
    let reg = crate::registry();
    let mut n = 0;
    for kind in reg.kinds().filter(|k| MINE.contains(&k.category)) {
        n += 1;
        assert!(!kind.summary.is_empty(), "{}", kind.name);
        let built = testkit::build(kind, &[]).unwrap_or_else(|e| panic!("{}: {e}", kind.name));
        let ni = built.spec.inputs.len();
        let mut h = Harness::new(built);
        let out = h.run(0.01, 1e-4, &|t| vec![0.3 + t; ni]);
        for (t, y) in &out {
            assert!(
                y.iter().all(|v| v.is_finite()),
                "{} at {t}: {y:?}",
                kind.name
            );
        }
        assert!(h.x.iter().all(|v| v.is_finite()), "{}", kind.name);
        // describe() reports the parameters read, with their defaults
        let (_, used) = reg
            .describe(kind.name, &Default::default())
            .unwrap()
            .unwrap();
        let mut names: Vec<_> = used.iter().map(|u| u.name.clone()).collect();
        names.sort();
        names.dedup();
        assert_eq!(
            names.len(),
            used.len(),
            "{} reads a parameter twice",
            kind.name
        );
    }
    assert!(n >= 40, "only {n} kinds");
}

#[test]
fn exact_interfaces() {
    let reg = crate::registry();
    let ports = |name: &str, params: &[(&str, ParamValue)]| {
        let b = testkit::build(reg.get(name).unwrap(), params).unwrap();
        let i: Vec<(String, Quantity, bool)> = b
            .spec
            .inputs
            .iter()
            .map(|p| (p.name.clone(), p.quantity, p.direct))
            .collect();
        let o: Vec<(String, Quantity)> = b
            .spec
            .outputs
            .iter()
            .map(|p| (p.name.clone(), p.quantity))
            .collect();
        (i, o, b.spec.states.len())
    };
    let s = |v: &str| ParamValue::Text(v.into());
    let q = Quantity::Position;

    let (i, o, _) = ports(
        "constant",
        &[
            ("value", ParamValue::Number(2.0)),
            ("quantity", s("position")),
        ],
    );
    assert!(i.is_empty());
    assert_eq!(o, vec![("y".into(), q)]);
    let (_, o, _) = ports("step", &[("quantity", s("position"))]);
    assert_eq!(o[0], ("y".into(), q));
    for k in ["ramp", "sine", "chirp", "square", "pulse_train", "playback"] {
        assert_eq!(ports(k, &[]).1[0].0, "y", "{k}");
    }

    let (i, o, n) = ports("pid", &[]);
    assert_eq!(i, vec![("r".into(), q, true), ("y".into(), q, true)]);
    assert_eq!(o, vec![("u".into(), Quantity::Voltage)]);
    assert_eq!(n, 0);

    let (i, o, n) = ports("sensor", &[]);
    assert_eq!(i, vec![("x".into(), q, true)]);
    assert_eq!(o, vec![("y".into(), q)]);
    assert_eq!(n, 0);
    let (i, _, n) = ports("sensor", &[("tau", ParamValue::Number(0.01))]);
    assert!(!i[0].2);
    assert_eq!(n, 1);

    let (i, o, _) = ports(
        "transport_delay",
        &[
            ("delay", ParamValue::Number(1e-3)),
            ("quantity", s("voltage")),
        ],
    );
    assert_eq!(i, vec![("u".into(), Quantity::Voltage, false)]);
    assert_eq!(o, vec![("y".into(), Quantity::Voltage)]);

    let (i, o, _) = ports(
        "gain",
        &[("quantity", s("position")), ("out", s("voltage"))],
    );
    assert_eq!(i, vec![("u".into(), q, true)]);
    assert_eq!(o, vec![("y".into(), Quantity::Voltage)]);

    let (i, _, _) = ports("sum", &[("signs", s("++-"))]);
    let names: Vec<_> = i.iter().map(|p| p.0.as_str()).collect();
    assert_eq!(names, ["u1", "u2", "u3"]);

    let (i, _, _) = ports("integrator", &[("reset_input", ParamValue::Number(1.0))]);
    assert_eq!(i[1].0, "reset");

    let (i, o, n) = ports("dc_motor", &[]);
    let names: Vec<_> = i.iter().map(|p| (p.0.as_str(), p.1)).collect();
    assert_eq!(
        names,
        [("v", Quantity::Voltage), ("t_load", Quantity::Torque)]
    );
    assert_eq!(
        o,
        vec![
            ("omega".into(), Quantity::AngularSpeed),
            ("i".into(), Quantity::Current),
            ("torque".into(), Quantity::Torque)
        ]
    );
    assert_eq!(n, 2);
    let (i, o, _) = ports("bldc", &[]);
    assert_eq!(i[0].0, "omega_ref");
    assert_eq!(i[1].0, "t_load");
    assert_eq!(o.len(), 3);

    // an unknown quantity name is rejected with the list of valid names
    let e = testkit::build(reg.get("constant").unwrap(), &[("quantity", s("pressur"))])
        .err()
        .unwrap();
    assert!(e.contains("quantity") && e.contains("pressure"), "{e}");
}
