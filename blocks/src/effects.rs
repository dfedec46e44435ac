//! The effect catalog (docs/effects.md): physical effects a model may lack, each
//! a rewrite that swaps a block for its richer variant (by parameters) or inserts a
//! block. A new effect is one entry here.

use servoscope_engine::diagram::{BlockDef, Diagram, ParamValue};
use servoscope_engine::effect::{
    add_block, bind, insert_after, redirect, set, wire, Effect, EffectParam, Size,
};

/// A parameter fitted within `bounds`, off (and neutral) at `off`.
const fn param(
    name: &'static str,
    bounds: (f64, f64),
    off: f64,
    log: bool,
    unit: &'static str,
) -> EffectParam {
    EffectParam::new(name, bounds, off, log, unit)
}

/// Lags and delays shorter than this share of the sample period are timing differences.
const SUB_SAMPLE: Size = Size::SamplePeriods(0.2);

/// Spool and play geometry below a micrometre is within machining tolerance.
const MICROMETRE: Size = Size::Absolute(1e-6);

/// Every effect of the catalog.
pub const CATALOG: &[Effect] = &[
    Effect {
        id: "laminar_orifice",
        attaches_to: &["four_way_valve", "orifice"],
        params: &[param("Re_t", (10.0, 5000.0), 10.0, true, "")],
        starts: &[&[10.0], &[100.0], &[1000.0], &[4000.0]],
        summary: "Reynolds-dependent discharge coefficient, Cd(Re) = Cd tanh(sqrt(Re/Re_t)) \
                  (Di Rito eqs. 4-10)",
        symptom: "bandwidth that falls at small amplitude; small steps slower than large ones",
        rewrite: laminar_orifice,
    },
    Effect {
        id: "stribeck_friction",
        attaches_to: &["mass"],
        params: &[
            param("Fc", (0.0, 2000.0), 0.0, false, "N"),
            param("Fs", (0.0, 3000.0), 0.0, false, "N"),
            param("vs", (1e-4, 0.05), 0.005, true, "m/s").neutral(None),
        ],
        starts: &[
            &[0.0, 0.0, 0.005],
            &[50.0, 80.0, 0.005],
            &[200.0, 300.0, 0.005],
            &[600.0, 900.0, 0.01],
        ],
        summary: "Coulomb + Stribeck + viscous friction on the piston, a static map of velocity",
        symptom: "flat spots and lag at velocity reversals; small-signal error; stick-slip",
        rewrite: |d, b, n| {
            set(d, b, &[("friction", ParamValue::Text("stribeck".into()))])?;
            bind(d, b, &[("fc", &n[0]), ("fs", &n[1]), ("vs", &n[2])])
        },
    },
    Effect {
        id: "lugre_friction",
        attaches_to: &["mass"],
        params: &[
            param("sigma0", (1e4, 1e8), 1e6, true, "N/m").neutral(None),
            // LuGre divides by the Stribeck curve, so its forces stay above 1 N.
            param("Fc", (1.0, 2000.0), 1.0, false, "N"),
            param("Fs", (1.0, 3000.0), 1.0, false, "N"),
            param("vs", (1e-4, 0.05), 0.005, true, "m/s").neutral(None),
        ],
        starts: &[
            &[1e6, 1.0, 1.0, 0.005],
            &[1e6, 50.0, 80.0, 0.005],
            &[1e6, 200.0, 300.0, 0.005],
            &[1e7, 600.0, 900.0, 0.01],
        ],
        summary: "LuGre dynamic friction with bristle state (Hussain eqs. 3.3-3.5), \
                  sigma1 = sqrt(sigma0 M)",
        symptom: "as Stribeck, plus pre-sliding and hysteresis",
        rewrite: |d, b, n| {
            set(d, b, &[("friction", ParamValue::Text("lugre".into()))])?;
            let pairs = [
                ("sigma0", &n[0]),
                ("fc", &n[1]),
                ("fs", &n[2]),
                ("vs", &n[3]),
            ];
            bind(d, b, &pairs.map(|(k, v)| (k, v.as_str())))
        },
    },
    Effect {
        id: "piston_leakage",
        attaches_to: &["cylinder"],
        params: &[param("C_l", (1e-14, 1e-10), 1e-14, true, "m^3/(s Pa)")],
        starts: &[&[1e-14], &[1e-12], &[1e-11], &[5e-11]],
        summary: "laminar cross-piston leakage Q_l = C_l (pa - pb)",
        symptom: "position error under load; pressure difference that decays in a hold",
        rewrite: |d, b, n| bind(d, b, &[("c_l", &n[0])]),
    },
    Effect {
        id: "spool_overlap",
        attaches_to: &["four_way_valve"],
        params: &[param("x_ol", (0.0, 1e-4), 0.0, false, "m").at_least(MICROMETRE)],
        starts: &[&[0.0], &[1e-5], &[3e-5], &[7e-5]],
        summary: "overlapped spool: each edge opens only past x_ol",
        symptom: "dead zone: tiny commands give no motion; steady error; limit cycles",
        rewrite: |d, b, n| bind(d, b, &[("x_ol", &n[0])]),
    },
    Effect {
        id: "spool_underlap",
        attaches_to: &["four_way_valve"],
        params: &[param("x_ul", (0.0, 5e-5), 0.0, false, "m").at_least(MICROMETRE)],
        starts: &[&[0.0], &[5e-6], &[2e-5]],
        summary: "underlapped spool: all four edges open by x_ul at null",
        symptom: "null leakage: chambers near Ps/2 with flow at rest; low pressure gain",
        rewrite: |d, b, n| bind(d, b, &[("x_ul", &n[0])]),
    },
    Effect {
        id: "supply_drop",
        attaches_to: &["pressure_source"],
        params: &[param("A_s", (1e-7, 1e-4), 1e-4, true, "m^2")],
        starts: &[&[1e-4], &[1e-5], &[2e-6]],
        summary: "supply line resistance into a supply node of 1e-4 m^3: the P port sees a \
                  pressure that dips with flow",
        symptom: "rate lower than predicted at high flow; supply pressure dips",
        rewrite: supply_drop,
    },
    Effect {
        id: "air_entrainment",
        attaches_to: &["cylinder", "volume"],
        // Below 1e-5 of free air the bulk modulus moves by under 1 % even at 1 MPa.
        params: &[param("eps", (0.0, 0.05), 0.0, false, "").at_least(Size::Absolute(1e-5))],
        starts: &[&[0.0], &[0.005], &[0.02]],
        summary: "entrained free air: bulk modulus falls at low pressure",
        symptom: "softer, slower pressure build-up at low pressure; lower resonance",
        rewrite: |d, b, n| bind(d, b, &[("eps", &n[0])]),
    },
    Effect {
        id: "hose_compliance",
        attaches_to: &["volume"],
        // Off at 1e11 Pa (a steel line, 1 % softer than its oil); meaningful below 1e10.
        params: &[param("beta_h", (1e7, 1e11), 1e11, true, "Pa").at_least(Size::Absolute(9e10))],
        starts: &[&[1e11], &[1e9], &[2e8]],
        summary: "a hose's wall stretches with pressure: the line's stiffness beta_h in \
                  series with its oil's bulk modulus",
        symptom: "pressure in a line builds and falls slower than the oil allows; a \
                  start-of-motion lag that grows with load while the line fills to load \
                  pressure",
        rewrite: hose_compliance,
    },
    Effect {
        id: "attachment_compliance",
        attaches_to: &["mass"],
        params: &[param("K_a", (1e5, 1e9), 1e9, true, "N/m")],
        starts: &[&[1e9], &[1e7], &[1e6]],
        summary: "rod (0.1 M) drives the load (0.9 M) through a spring K_a with 5 % damping",
        symptom: "resonance peak in the frequency response; ringing after steps",
        rewrite: |d, b, n| bind(d, b, &[("k_a", &n[0])]),
    },
    Effect {
        id: "backlash",
        attaches_to: &["mass"],
        params: &[param("b", (0.0, 5e-4), 0.0, false, "m").at_least(MICROMETRE)],
        starts: &[&[0.0], &[2e-5], &[1e-4]],
        summary: "play of +-b in the attachment (K_a = 1e8 N/m outside the play)",
        symptom: "dead band in the mechanical path; hinge play",
        rewrite: |d, b, n| {
            set(d, b, &[("k_a", ParamValue::Number(1e8))])?;
            bind(d, b, &[("play", &n[0])])
        },
    },
    Effect {
        id: "control_delay",
        attaches_to: &["pid"],
        params: &[param("T_d", (0.0, 0.01), 0.0, false, "s").at_least(SUB_SAMPLE)],
        starts: &[&[0.0], &[0.001], &[0.004]],
        summary: "the valve command reaches the valve T_d later (pure delay)",
        symptom: "extra phase lag growing with frequency; more overshoot",
        rewrite: control_delay,
    },
    Effect {
        id: "spool_rate_limit",
        attaches_to: &["ddv_spool"],
        params: &[param("v_max", (1e-3, 1.0), 1.0, true, "m/s")],
        starts: &[&[1.0], &[0.05], &[0.01]],
        summary: "spool velocity limited, |dxv/dt| <= v_max",
        symptom: "valve slower at large amplitude only",
        rewrite: |d, b, n| bind(d, b, &[("v_max", &n[0])]),
    },
    Effect {
        id: "sensor_lag",
        attaches_to: &["sensor"],
        params: &[param("tau_s", (0.0, 0.02), 0.0, false, "s").at_least(SUB_SAMPLE)],
        starts: &[&[0.0], &[0.003], &[0.01]],
        summary: "the measured position is the rod position through a first-order lag",
        symptom: "measured position lags; extra phase in the loop",
        rewrite: |d, b, n| bind(d, b, &[("tau", &n[0])]),
    },
    Effect {
        id: "rod_diameter",
        attaches_to: &["cylinder"],
        // A 1 % area difference is a rod about 0.5 mm off at these sizes.
        params: &[param("k_ab", (0.5, 1.15), 1.0, false, "").at_least(Size::Absolute(0.01))],
        starts: &[&[1.0], &[0.85], &[1.1]],
        summary: "rod-side (annulus) area k_ab times the drawing's: a rod of another diameter",
        symptom: "retraction speed or rod-side pressure off while extension fits; a \
                  retraction flow balance that fits another rod",
        rewrite: rod_diameter,
    },
    Effect {
        id: "speed_sensor_scale",
        attaches_to: &["sensor"],
        params: &[param("k_s", (0.7, 1.4), 1.0, false, "").at_least(Size::Absolute(0.01))],
        starts: &[&[1.0], &[0.88], &[1.14]],
        summary: "a speed sensor reads k_s times the true speed (a wrong counts-to-speed \
                  constant); its controller regulates the reading",
        symptom: "measured speed off by one factor in both directions against the flow \
                  it must deliver",
        rewrite: speed_sensor_scale,
    },
    Effect {
        id: "pump_leakage",
        attaches_to: &["pump"],
        params: &[param("K_L", (1e-14, 1e-10), 1e-14, true, "m^3/(s Pa)")],
        starts: &[&[1e-14], &[1e-12], &[1e-11]],
        summary: "pump delivered flow Q = D omega - K_L dp",
        symptom: "flow loss growing with pressure; static error under load",
        rewrite: |d, b, n| bind(d, b, &[("k_l", &n[0])]),
    },
    Effect {
        id: "motor_current_limit",
        attaches_to: &["dc_motor"],
        // Off at 10 kA; a limit above 5 kA limits no motor these blocks model.
        params: &[param("i_max", (0.1, 1e4), 1e4, true, "A").at_least(Size::Absolute(5e3))],
        starts: &[&[1e4], &[50.0], &[10.0]],
        summary: "the motor drive limits the armature current to i_max",
        symptom: "speed under load falls short of what the supply voltage allows, and a \
                  start under load that accelerates at a constant torque",
        rewrite: |d, b, n| bind(d, b, &[("i_max", &n[0])]),
    },
    Effect {
        id: "valve_switching_delay",
        attaches_to: &["onoff_valve"],
        params: &[param("T_sw", (0.0, 0.3), 0.0, false, "s").at_least(SUB_SAMPLE)],
        starts: &[&[0.0], &[0.02], &[0.1]],
        summary: "an on/off valve opens T_sw after its command",
        symptom: "load-dependent start-of-motion lag",
        rewrite: |d, b, n| bind(d, b, &[("t_sw", &n[0])]),
    },
    Effect {
        id: "valve_restriction",
        attaches_to: &["onoff_valve"],
        // Within 10 % of the drawn area is the discharge coefficient's own uncertainty.
        params: &[param("k_A", (1e-4, 1.0), 1.0, true, "").at_least(Size::Absolute(0.1))],
        starts: &[&[1.0], &[1e-2], &[2e-3]],
        summary: "an on/off valve opens to k_A times its drawn flow area: a small cartridge \
                  valve, not an ideal switch",
        symptom: "a low-pressure chamber that dips below the reservoir or accumulator while \
                  it draws make-up flow through the valve",
        rewrite: valve_restriction,
    },
];

/// Laminar orifice: an orifice block switches to the Reynolds law; either binds Re_t.
fn laminar_orifice(d: &mut Diagram, b: &str, n: &[String]) -> Result<(), String> {
    if d.blocks[b].kind == "orifice" {
        set(d, b, &[("law", ParamValue::Text("reynolds".into()))])?;
    }
    bind(d, b, &[("re_t", &n[0])])
}

/// Control delay: a transport delay after the controller's output.
fn control_delay(d: &mut Diagram, b: &str, n: &[String]) -> Result<(), String> {
    let out = quantity_param(d, b, "out", "voltage");
    let delay = BlockDef::new("transport_delay")
        .with("quantity", out.as_str())
        .with("delay", n[0].as_str());
    insert_after(d, &format!("{b}.u"), &format!("{b}_delay"), delay, "u", "y")
}

/// Rod diameter: the annulus area times `k_ab`. A model parameter named as the area is
/// scaled where it is declared, so every use of it (a chamber volume, say) follows.
fn rod_diameter(d: &mut Diagram, b: &str, n: &[String]) -> Result<(), String> {
    let params = &d.blocks[b].params;
    let ab = match params.get("ab") {
        Some(ab) if params.get("ap") != Some(ab) => ab.clone(),
        _ => return Err(format!("'{b}' is a double-rod cylinder (ab = ap)")),
    };
    let scaled = |v: &ParamValue| {
        times(v, &n[0]).ok_or_else(|| format!("'{b}.ab' is not a number or an expression"))
    };
    if let ParamValue::Text(name) = &ab {
        if let Some(at) = d.parameters.get_index_of(name) {
            let value = ParamValue::Text(scaled(&d.parameters[at].value)?);
            d.parameters[at].value = value;
            // Parameters resolve in order: the factor moves ahead of the area.
            let from = d
                .parameters
                .get_index_of(&n[0])
                .ok_or("the factor is undeclared")?;
            d.parameters.move_index(from, at);
            return Ok(());
        }
    }
    let area = scaled(&ab)?;
    set(d, b, &[("ab", ParamValue::Text(area))])
}

/// Speed sensor scale: the sensor's gain times `k_s`. Position sensors are declined: in
/// a position loop their scale is the model's length scale, traded against its areas.
fn speed_sensor_scale(d: &mut Diagram, b: &str, n: &[String]) -> Result<(), String> {
    let q = quantity_param(d, b, "quantity", "position");
    if !["angular_speed", "velocity"].contains(&q.as_str()) {
        return Err(format!("'{b}' measures {q}, not a speed"));
    }
    let gain = match d.blocks[b].params.get("gain") {
        None => n[0].clone(),
        Some(g) => {
            times(g, &n[0]).ok_or_else(|| format!("'{b}.gain' is not a number or an expression"))?
        }
    };
    set(d, b, &[("gain", ParamValue::Text(gain))])
}

/// Valve restriction: this valve's open area times `k_A` (a shared area parameter stays
/// as it is for the other valves).
fn valve_restriction(d: &mut Diagram, b: &str, n: &[String]) -> Result<(), String> {
    let area = match d.blocks[b].params.get("area") {
        None => return Err(format!("'{b}' has no drawn area to restrict")),
        Some(a) => {
            times(a, &n[0]).ok_or_else(|| format!("'{b}.area' is not a number or an expression"))?
        }
    };
    set(d, b, &[("area", ParamValue::Text(area))])
}

/// Hose compliance: the node's drawn bulk modulus in series with the wall's.
fn hose_compliance(d: &mut Diagram, b: &str, n: &[String]) -> Result<(), String> {
    let beta = match d.blocks[b].params.get("beta") {
        None => return Err(format!("'{b}' draws no bulk modulus to soften")),
        Some(v) => {
            expression(v).ok_or_else(|| format!("'{b}.beta' is not a number or an expression"))?
        }
    };
    let softened = format!("1 / (1 / {beta} + 1 / {})", n[0]);
    set(d, b, &[("beta", ParamValue::Text(softened))])
}

/// The expression `value` times the parameter `factor`; None for a list or a table.
fn times(value: &ParamValue, factor: &str) -> Option<String> {
    expression(value).map(|e| format!("{e} * {factor}"))
}

/// A number or an expression as one term of a larger expression (an expression in
/// brackets); None for a list or a table.
fn expression(value: &ParamValue) -> Option<String> {
    match value {
        ParamValue::Number(x) => Some(format!("{x:e}")),
        ParamValue::Text(t) => Some(format!("({t})")),
        _ => None,
    }
}

/// Every effect of the catalog, as a list.
pub fn catalog() -> Vec<Effect> {
    CATALOG.to_vec()
}

/// The effect with this id.
pub fn effect(id: &str) -> Option<Effect> {
    catalog().into_iter().find(|e| e.id == id)
}

/// The effect with this id, or a one-line error suggesting a close id and listing them all.
pub fn find_effect(id: &str) -> Result<Effect, String> {
    effect(id).ok_or_else(|| {
        let ids: Vec<&str> = CATALOG.iter().map(|e| e.id).collect();
        format!(
            "unknown effect '{id}'{} (effects: {})",
            servoscope_engine::suggest::did_you_mean(id, ids.iter().copied()),
            ids.join(", ")
        )
    })
}

/// A quantity parameter of a block as written (text), or its default.
fn quantity_param(d: &Diagram, block: &str, name: &str, default: &str) -> String {
    match d.blocks[block].params.get(name) {
        Some(ParamValue::Text(t)) => t.clone(),
        _ => default.to_string(),
    }
}

/// Supply line: source -> orifice (A_s) -> node volume (1e-4 m^3) -> every valve P port;
/// the valves' drawn flow leaves the node.
fn supply_drop(d: &mut Diagram, b: &str, n: &[String]) -> Result<(), String> {
    let from = format!("{b}.p");
    let consumers: Vec<String> = d
        .wires
        .iter()
        .filter(|w| w.from == from)
        .flat_map(|w| w.to.clone())
        .collect();
    let valves: Vec<String> = consumers
        .iter()
        .filter_map(|c| {
            let (blk, port) = c.rsplit_once('.')?;
            (port == "ps"
                && d.blocks
                    .get(blk)
                    .is_some_and(|x| x.kind == "four_way_valve"))
            .then(|| blk.to_string())
        })
        .collect();
    if valves.is_empty() {
        return Err(format!(
            "supply_drop needs '{b}' to feed a four_way_valve P port"
        ));
    }
    let (line, node, sink) = (
        format!("{b}_line"),
        format!("{b}_node"),
        format!("{b}_draw"),
    );
    let cd = d.blocks[&valves[0]]
        .params
        .get("cd")
        .cloned()
        .unwrap_or(ParamValue::Number(0.67));
    let rho = d.blocks[&valves[0]]
        .params
        .get("rho")
        .cloned()
        .unwrap_or(ParamValue::Number(850.0));
    let p0 = d.blocks[b]
        .params
        .get("p")
        .cloned()
        .unwrap_or(ParamValue::Number(0.0));
    let mut line_def = BlockDef::new("orifice").with("area", n[0].as_str());
    line_def.params.insert("cd".into(), cd);
    line_def.params.insert("rho".into(), rho);
    let mut node_def = BlockDef::new("volume")
        .with("volume", 1e-4)
        .with("inputs", (1 + valves.len()) as f64);
    if let Some(beta) = d
        .blocks
        .values()
        .find_map(|x| x.params.get("beta").cloned())
    {
        node_def.params.insert("beta".into(), beta);
    }
    node_def.params.insert("p0".into(), p0);
    redirect(d, &from, &format!("{node}.p"));
    add_block(d, &line, line_def, b)?;
    add_block(d, &node, node_def, b)?;
    wire(d, &from, &format!("{line}.p1"));
    wire(d, &format!("{node}.p"), &format!("{line}.p2"));
    wire(d, &format!("{line}.q"), &format!("{node}.q1"));
    for (k, v) in valves.iter().enumerate() {
        let neg = format!("{sink}{k}");
        add_block(
            d,
            &neg,
            BlockDef::new("gain")
                .with("k", -1.0)
                .with("quantity", "flow"),
            b,
        )?;
        wire(d, &format!("{v}.qp"), &format!("{neg}.u"));
        wire(d, &format!("{neg}.y"), &format!("{node}.q{}", k + 2));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use servoscope_engine::expr::Scope;
    use servoscope_engine::Model;

    fn ddv() -> Model {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/ddv_actuator.ron");
        Model::load(std::path::Path::new(path)).unwrap()
    }

    #[test]
    fn every_effect_applies_to_the_reference_actuator_and_compiles() {
        let m = ddv();
        let reg = crate::registry();
        let mut applied = 0;
        for e in catalog() {
            for b in e.targets(&m.diagram) {
                let d = e
                    .apply(&m.diagram, &b)
                    .unwrap_or_else(|err| panic!("{} on {b}: {err}", e.id));
                for n in e.param_names(&b) {
                    assert!(d.parameters[&n].bounds.is_some(), "{n} has bounds");
                }
                let model = Model::from_diagram(d);
                model
                    .compile(&reg, &Scope::new())
                    .unwrap_or_else(|err| panic!("{} on {b}: {err}", e.id));
                applied += 1;
            }
        }
        assert_eq!(applied, 13, "13 (effect, block) candidates on ddv_actuator");
    }

    fn eha_pump() -> Model {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/eha_pump.ron");
        Model::load(std::path::Path::new(path)).unwrap()
    }

    #[test]
    fn rod_speed_scale_and_restriction_attach_to_their_blocks_only() {
        let (rod, speed) = (
            effect("rod_diameter").unwrap(),
            effect("speed_sensor_scale").unwrap(),
        );
        let ddv = ddv();
        assert!(rod.targets(&ddv.diagram).is_empty(), "double-rod cylinder");
        assert!(speed.targets(&ddv.diagram).is_empty(), "position sensor");
        let m = eha_pump();
        assert_eq!(rod.targets(&m.diagram), ["cylinder"]);
        assert_eq!(speed.targets(&m.diagram), ["speed_sensor"]);

        // The area is scaled where the model declares it, so the rod-side dead volume
        // that uses it follows.
        let d = rod.apply(&m.diagram, "cylinder").unwrap();
        let scope: Scope = [("cylinder_k_ab".to_string(), 0.9)].into();
        let p = Model::from_diagram(d).parameters(&scope).unwrap();
        assert!((p["A_B"] - 0.9 * 0.001649336).abs() < 1e-15, "{}", p["A_B"]);
        // A restriction scales its own valve, not the area parameter it shares.
        let d = effect("valve_restriction")
            .unwrap()
            .apply(&m.diagram, "v3")
            .unwrap();
        assert_eq!(
            d.blocks["v3"].params["area"],
            ParamValue::Text("(A_V23) * v3_k_A".into())
        );
        assert_eq!(
            d.blocks["v2"].params["area"],
            m.diagram.blocks["v2"].params["area"]
        );
        let d = speed.apply(&m.diagram, "speed_sensor").unwrap();
        assert_eq!(
            d.blocks["speed_sensor"].params["gain"],
            ParamValue::Text("speed_sensor_k_s".into())
        );
    }

    #[test]
    fn a_current_limit_binds_the_motor_drive() {
        let e = effect("motor_current_limit").unwrap();
        assert!(e.targets(&ddv().diagram).is_empty(), "no dc_motor");
        let m = eha_pump();
        assert_eq!(e.targets(&m.diagram), ["motor"]);
        let d = e.apply(&m.diagram, "motor").unwrap();
        assert_eq!(
            d.blocks["motor"].params["i_max"],
            ParamValue::Text("motor_i_max".into())
        );
        assert_eq!(d.parameters["motor_i_max"].bounds, Some((0.1, 1e4)));
    }

    #[test]
    fn a_hose_softens_its_own_node_only() {
        let e = effect("hose_compliance").unwrap();
        let m = eha_pump();
        assert_eq!(
            e.targets(&m.diagram),
            ["node_p", "node_t", "node_a", "node_b"]
        );
        let d = e.apply(&m.diagram, "node_a").unwrap();
        assert_eq!(
            d.blocks["node_b"].params["beta"],
            m.diagram.blocks["node_b"].params["beta"]
        );
        // 1.2 GPa of oil in series with a 0.4 GPa wall: 0.3 GPa.
        let scope: Scope = [
            ("node_a_beta_h".to_string(), 0.4e9),
            ("beta".to_string(), 1.2e9),
        ]
        .into();
        let ParamValue::Text(t) = &d.blocks["node_a"].params["beta"] else {
            panic!("beta is an expression")
        };
        let v = servoscope_engine::expr::eval(t, &scope).unwrap();
        assert!((v - 0.3e9).abs() < 1.0, "{v}");
    }

    #[test]
    fn applying_twice_or_to_the_wrong_kind_is_refused() {
        let m = ddv();
        let e = effect("piston_leakage").unwrap();
        let once = e.apply(&m.diagram, "cylinder").unwrap();
        assert!(e.apply(&once, "cylinder").unwrap_err().contains("already"));
        assert!(e
            .apply(&m.diagram, "valve")
            .unwrap_err()
            .contains("attaches to cylinder"));
        assert!(e
            .apply(&m.diagram, "nope")
            .unwrap_err()
            .contains("no block 'nope'"));
    }

    #[test]
    fn effects_at_their_off_values_leave_the_response_unchanged() {
        use servoscope_engine::{simulate, Inputs, RunSpec};
        let m = ddv();
        let reg = crate::registry();
        let sim = m.diagram.simulation.clone();
        let run = |model: &Model| {
            let mut c = model.compile(&reg, &Scope::new()).unwrap();
            let mut inputs = Inputs::none(&c);
            inputs.series[0] = Some(servoscope_engine::Series::new(
                vec![0.0, 0.01, 0.011, 0.2],
                vec![0.0, 0.0, 1e-3, 1e-3],
            ));
            let spec = RunSpec {
                t_start: 0.0,
                t_end: 0.2,
                breakpoints: vec![0.01, 0.011],
                ..RunSpec::default()
            };
            simulate(&mut c, &sim, &mut inputs, &spec, &mut |_| true).unwrap()
        };
        let base = run(&m);
        let x0 = base.channel("x").unwrap();
        for id in [
            "piston_leakage",
            "spool_overlap",
            "sensor_lag",
            "control_delay",
            "air_entrainment",
            "supply_drop",
        ] {
            let e = effect(id).unwrap();
            let b = &e.targets(&m.diagram)[0];
            let tr = run(&Model::from_diagram(e.apply(&m.diagram, b).unwrap()));
            let x = tr.channel("x").unwrap();
            let worst = x
                .iter()
                .zip(x0)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(
                worst < 2e-5,
                "{id}: off value moves x by {worst} m (1 mm step)"
            );
        }
    }
}
