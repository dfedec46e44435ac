//! The mechanism of physical effects: an effect is data (id, the block kinds it
//! attaches to, its parameters with bounds) plus a rewrite of the [`Diagram`]. The
//! catalog itself lives in the `blocks` crate; the engine only applies it.

use crate::diagram::{BlockDef, Diagram, ParamValue, Parameter, Wire};
use serde::Serialize;

/// One parameter an effect adds to the model, with its fit bounds (SI).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct EffectParam {
    /// Short name; the model parameter is `{block}_{name}`.
    pub name: &'static str,
    pub lo: f64,
    pub hi: f64,
    /// Value that leaves the effect (almost) off: where a fit starts.
    pub off: f64,
    /// Fit in log coordinates (bounds spanning decades).
    pub log: bool,
    pub unit: &'static str,
    /// The value at which the effect vanishes (zero lag, zero leakage, a rigid
    /// attachment), or None for a shape parameter that matters only while another
    /// parameter of the effect is on (a Stribeck velocity, a bristle stiffness).
    pub neutral: Option<f64>,
    /// The smallest distance from `neutral` that means something physical.
    pub meaningful: Size,
}

/// The smallest physically meaningful size of an effect parameter.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Size {
    /// Any size the data resolve.
    Any,
    /// An absolute size in the parameter's unit (SI).
    Absolute(f64),
    /// A fraction of the measurements' sample period (lags and delays): a shorter one is
    /// a timing difference between two recordings, not a physical lag.
    SamplePeriods(f64),
}

impl Size {
    /// The threshold in SI for measurements sampled every `dt` seconds.
    pub fn threshold(self, dt: f64) -> f64 {
        match self {
            Size::Any => 0.0,
            Size::Absolute(v) => v,
            Size::SamplePeriods(k) => k * dt,
        }
    }
}

impl EffectParam {
    /// A parameter fitted in `lo ..= hi`, starting from `off`, with the effect neutral
    /// at `off` and meaningful at any size (refine with [`Self::neutral`] and
    /// [`Self::at_least`]).
    pub const fn new(
        name: &'static str,
        (lo, hi): (f64, f64),
        off: f64,
        log: bool,
        unit: &'static str,
    ) -> Self {
        EffectParam {
            name,
            lo,
            hi,
            off,
            log,
            unit,
            neutral: Some(off),
            meaningful: Size::Any,
        }
    }
    /// The same parameter neutral at `value` (None: a shape parameter).
    pub const fn neutral(mut self, value: Option<f64>) -> Self {
        self.neutral = value;
        self
    }
    /// The same parameter, meaningful only from `size` on.
    pub const fn at_least(mut self, size: Size) -> Self {
        self.meaningful = size;
        self
    }
}

/// A diagram rewrite: adds the effect to block `block`, whose parameters are named in
/// `names` (same order as the effect's parameters). Errors say why it does not apply.
pub type Rewrite = fn(&mut Diagram, block: &str, names: &[String]) -> Result<(), String>;

/// A catalogued physical effect.
#[derive(Clone, Copy)]
pub struct Effect {
    pub id: &'static str,
    pub attaches_to: &'static [&'static str],
    pub params: &'static [EffectParam],
    /// Starting points tried before the local fit (the global fallback), as values
    /// for the effect's parameters; the first is "off".
    pub starts: &'static [&'static [f64]],
    pub summary: &'static str,
    pub symptom: &'static str,
    pub rewrite: Rewrite,
}

impl std::fmt::Debug for Effect {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Effect").field("id", &self.id).finish()
    }
}

impl Effect {
    /// Names of the model parameters this effect adds to `block`.
    pub fn param_names(&self, block: &str) -> Vec<String> {
        self.params
            .iter()
            .map(|p| format!("{}_{}", block.replace('/', "_"), p.name))
            .collect()
    }

    /// The catalogued starting points for `block`, as model-parameter values.
    pub fn start_scopes(&self, block: &str) -> Vec<crate::expr::Scope> {
        let names = self.param_names(block);
        self.starts
            .iter()
            .map(|s| names.iter().cloned().zip(s.iter().copied()).collect())
            .collect()
    }

    /// A new diagram with the effect on `block`: its parameters declared (at their
    /// "off" values, with bounds) and the block rewritten. The input is untouched.
    pub fn apply(&self, d: &Diagram, block: &str) -> Result<Diagram, String> {
        let Some(def) = d.blocks.get(block) else {
            return Err(format!("no block '{block}' in the model"));
        };
        if !self.attaches_to.contains(&def.kind.as_str()) {
            return Err(format!(
                "effect '{}' attaches to {}, not to block '{block}' ({})",
                self.id,
                self.attaches_to.join(", "),
                def.kind
            ));
        }
        let names = self.param_names(block);
        if names.iter().any(|n| d.parameters.contains_key(n)) {
            return Err(format!(
                "effect '{}' is already on block '{block}'",
                self.id
            ));
        }
        let mut out = d.clone();
        for (p, n) in self.params.iter().zip(&names) {
            out.parameters.insert(
                n.clone(),
                Parameter {
                    value: ParamValue::Number(p.off),
                    unit: p.unit.into(),
                    bounds: Some((p.lo, p.hi)),
                    doc: format!("{} on {block}", self.id),
                },
            );
        }
        (self.rewrite)(&mut out, block, &names)?;
        Ok(out)
    }

    /// Blocks of `d` this effect applies to (top level): of a kind it attaches to, and
    /// accepted by its rewrite (which declines, say, a rod effect on a double-rod
    /// cylinder).
    pub fn targets(&self, d: &Diagram) -> Vec<String> {
        d.blocks
            .iter()
            .filter(|(n, b)| {
                self.attaches_to.contains(&b.kind.as_str()) && self.apply(d, n).is_ok()
            })
            .map(|(n, _)| n.clone())
            .collect()
    }
}

/// The label of the model version that adds `effect` to `block`, as histories and
/// error ladders show it: `+sensor_lag on sensor`.
pub fn version_label(effect: &str, block: &str) -> String {
    format!("+{effect} on {block}")
}

/// Sets block parameters to refer to model parameters: `pairs` of (block param, model param).
pub fn bind(d: &mut Diagram, block: &str, pairs: &[(&str, &str)]) -> Result<(), String> {
    let b = d
        .blocks
        .get_mut(block)
        .ok_or_else(|| format!("no block '{block}'"))?;
    for (bp, mp) in pairs {
        b.params
            .insert(bp.to_string(), ParamValue::Text(mp.to_string()));
    }
    Ok(())
}

/// Sets block parameters to fixed values.
pub fn set(d: &mut Diagram, block: &str, pairs: &[(&str, ParamValue)]) -> Result<(), String> {
    let b = d
        .blocks
        .get_mut(block)
        .ok_or_else(|| format!("no block '{block}'"))?;
    for (bp, v) in pairs {
        b.params.insert(bp.to_string(), v.clone());
    }
    Ok(())
}

/// Makes every reader of `from` (`block.port`: wires and outports) read `new_from`
/// instead; returns how many readers moved.
pub fn redirect(d: &mut Diagram, from: &str, new_from: &str) -> usize {
    let mut moved = 0;
    for w in d.wires.iter_mut().filter(|w| w.from == from) {
        w.from = new_from.to_string();
        moved += w.to.len();
    }
    for o in d.outports.iter_mut().filter(|o| o.from == from) {
        o.from = new_from.to_string();
        moved += 1;
    }
    moved
}

/// Adds a block, placed near `near` in the editor layout.
pub fn add_block(d: &mut Diagram, name: &str, def: BlockDef, near: &str) -> Result<(), String> {
    if d.blocks.contains_key(name) {
        return Err(format!("a block '{name}' exists already"));
    }
    d.blocks.insert(name.to_string(), def);
    if let Some(&(x, y)) = d.layout.get(near) {
        d.layout.insert(name.to_string(), (x + 80.0, y + 60.0));
    }
    Ok(())
}

/// Adds a wire.
pub fn wire(d: &mut Diagram, from: &str, to: &str) {
    d.wires.push(Wire {
        from: from.to_string(),
        to: vec![to.to_string()],
    });
}

/// Inserts `new_block` (with ports `input` -> `output`) after `from` (`block.port`):
/// the readers of `from` now read `new_block.output`.
pub fn insert_after(
    d: &mut Diagram,
    from: &str,
    new_name: &str,
    new_block: BlockDef,
    input: &str,
    output: &str,
) -> Result<(), String> {
    let owner = Diagram::split_port(from).0.to_string();
    add_block(d, new_name, new_block, &owner)?;
    if redirect(d, from, &format!("{new_name}.{output}")) == 0 {
        return Err(format!("nothing reads '{from}'"));
    }
    wire(d, from, &format!("{new_name}.{input}"));
    Ok(())
}
