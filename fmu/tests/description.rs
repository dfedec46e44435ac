//! modelDescription.xml of the reference actuator: variables with their SI units and
//! base-unit exponents, parameters with start and bounds, and a token that changes with
//! the model and only with it.

use servoscope_engine::Model;
use servoscope_fmu::export::{package, Package};
use servoscope_fmu::FmiVersion;
use std::path::PathBuf;

fn ddv() -> Model {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/ddv_actuator.ron");
    Model::load(&path).unwrap()
}

fn describe(model: &Model, version: FmiVersion) -> Package {
    package(model, &servoscope_blocks::registry(), version).unwrap()
}

fn variable<'a>(doc: &'a roxmltree::Document, tag: &str, name: &str) -> roxmltree::Node<'a, 'a> {
    doc.descendants()
        .find(|n| n.has_tag_name(tag) && n.attribute("name") == Some(name))
        .unwrap_or_else(|| panic!("no {tag} '{name}'"))
}

#[test]
fn fmi3_description_declares_units_inputs_outputs_and_tunable_parameters() {
    let p = describe(&ddv(), FmiVersion::V3);
    let doc = roxmltree::Document::parse(&p.description).unwrap();
    let root = doc.root_element();
    assert_eq!(root.attribute("fmiVersion"), Some("3.0"));
    assert_eq!(root.attribute("instantiationToken"), Some(p.token.as_str()));
    assert!(root
        .attribute("generationTool")
        .unwrap()
        .starts_with("Servoscope"));
    assert_eq!(
        root.attribute("description"),
        Some("DDV-controlled double-ended cylinder under P position control")
    );

    // Pa = kg m^-1 s^-2
    let pa = variable(&doc, "Unit", "Pa");
    let base = pa.first_element_child().unwrap();
    assert_eq!(
        (
            base.attribute("kg"),
            base.attribute("m"),
            base.attribute("s")
        ),
        (Some("1"), Some("-1"), Some("-2"))
    );
    // N s/m = kg s^-1
    let damping = variable(&doc, "Unit", "N s/m")
        .first_element_child()
        .unwrap();
    assert_eq!(
        (damping.attribute("kg"), damping.attribute("s")),
        (Some("1"), Some("-1"))
    );
    assert_eq!(damping.attribute("m"), None);

    let x_cmd = variable(&doc, "Float64", "x_cmd");
    assert_eq!(x_cmd.attribute("causality"), Some("input"));
    assert_eq!(x_cmd.attribute("unit"), Some("m"));
    assert_eq!(x_cmd.attribute("start"), Some("0"));
    let f_load = variable(&doc, "Float64", "f_load");
    assert_eq!(f_load.attribute("unit"), Some("N"));

    let pa_out = variable(&doc, "Float64", "pa");
    assert_eq!(pa_out.attribute("causality"), Some("output"));
    assert_eq!(pa_out.attribute("unit"), Some("Pa"));
    let outputs: Vec<&str> = doc
        .descendants()
        .filter(|n| n.has_tag_name("Output"))
        .filter_map(|n| n.attribute("valueReference"))
        .collect();
    assert_eq!(outputs.len(), 5);
    assert!(outputs.contains(&pa_out.attribute("valueReference").unwrap()));

    let beta = variable(&doc, "Float64", "beta");
    assert_eq!(beta.attribute("causality"), Some("parameter"));
    assert_eq!(beta.attribute("variability"), Some("tunable"));
    assert_eq!(beta.attribute("unit"), Some("Pa"));
    let num = |a: &str| beta.attribute(a).unwrap().parse::<f64>().unwrap();
    assert_eq!(
        (num("start"), num("min"), num("max")),
        (1.2e9, 0.72e9, 1.68e9)
    );
    // An expression parameter exports its SI value: wn = 2 pi 25 rad/s.
    let wn = variable(&doc, "Float64", "wn");
    let start: f64 = wn.attribute("start").unwrap().parse().unwrap();
    assert!((start - 2.0 * std::f64::consts::PI * 25.0).abs() < 1e-12);
    assert_eq!(wn.attribute("unit"), Some("rad/s"));
    // Dimensionless parameters carry no unit.
    assert_eq!(variable(&doc, "Float64", "Cd").attribute("unit"), None);
    assert_eq!((p.inputs, p.outputs, p.parameters), (2, 5, 18));
}

#[test]
fn fmi2_description_uses_scalar_variables_and_a_guid() {
    let p = describe(&ddv(), FmiVersion::V2);
    let doc = roxmltree::Document::parse(&p.description).unwrap();
    let root = doc.root_element();
    assert_eq!(root.attribute("fmiVersion"), Some("2.0"));
    assert_eq!(root.attribute("guid"), Some(p.token.as_str()));
    let beta = variable(&doc, "ScalarVariable", "beta");
    let real = beta.first_element_child().unwrap();
    assert_eq!(real.tag_name().name(), "Real");
    assert_eq!(real.attribute("unit"), Some("Pa"));
    // Outputs are named by their 1-based index among the variables.
    let index: usize = doc
        .descendants()
        .find(|n| n.has_tag_name("Unknown"))
        .and_then(|n| n.attribute("index"))
        .unwrap()
        .parse()
        .unwrap();
    let nth = doc
        .descendants()
        .filter(|n| n.has_tag_name("ScalarVariable"))
        .nth(index - 1)
        .unwrap();
    assert_eq!(nth.attribute("causality"), Some("output"));
}

#[test]
fn the_token_is_stable_and_follows_the_model() {
    let model = ddv();
    let a = describe(&model, FmiVersion::V3).token;
    assert_eq!(
        a,
        describe(&ddv(), FmiVersion::V3).token,
        "same model, same token"
    );
    assert_ne!(
        a,
        describe(&model, FmiVersion::V2).token,
        "FMI 2 and 3 differ"
    );
    let mut stiffer = model.clone();
    let values = [("beta".to_string(), 1.5e9)].into_iter().collect();
    servoscope_engine::diagram::set_parameters_si(&mut stiffer.diagram, &values);
    assert_ne!(
        a,
        describe(&stiffer, FmiVersion::V3).token,
        "new parameters, new token"
    );
    assert!(
        a.starts_with('{') && a.ends_with('}') && a.len() == 38,
        "{a}"
    );
}
