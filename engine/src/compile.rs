//! From a [`Diagram`] to a [`Compiled`] model: resolve parameters, build blocks,
//! flatten subsystems, type-check wires, order blocks by direct feedthrough and find
//! the algebraic loops (strongly connected components of the feedthrough graph).
//! Every error names the file, the block path and the port.

use crate::algebraic_loop::Newton;
use crate::block::{Block, Built, Port, SampleTime};
use crate::compiled::{
    AlgebraicLoop, BlockInfo, Compiled, Evaluated, OutSignal, RootInput, Slot, Step,
};
use crate::diagram::{BlockDef, Diagram, ParamValue, Parameter};
use crate::error::{Error, Result};
use crate::evaluator::Evaluator;
use crate::expr::{eval, Scope};
use crate::load::{line_of, load_diagram};
use crate::params::Params;
use crate::registry::Registry;
use crate::suggest::did_you_mean;
use crate::units::{parse_unit, Quantity};
use petgraph::algo::{tarjan_scc, toposort};
use petgraph::graph::{DiGraph, NodeIndex};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Where a diagram came from: the file (for messages and relative subsystem paths)
/// and its text (for line numbers).
#[derive(Clone, Debug, Default)]
pub struct Source {
    pub path: Option<PathBuf>,
    pub text: String,
}

impl Source {
    pub fn file(path: &Path) -> Self {
        Source {
            path: Some(path.to_path_buf()),
            text: std::fs::read_to_string(path).unwrap_or_default(),
        }
    }
    fn name(&self) -> String {
        self.path
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "<model>".into())
    }
    fn dir(&self) -> PathBuf {
        self.path
            .as_ref()
            .and_then(|p| p.parent().map(Path::to_path_buf))
            .unwrap_or_else(|| PathBuf::from("."))
    }
    /// `file:line: ` for the first line containing `needle`, else `file: `.
    fn at(&self, needle: &str) -> String {
        match line_of(&self.text, needle) {
            Some(l) => format!("{}:{l}: ", self.name()),
            None => format!("{}: ", self.name()),
        }
    }
    /// A compile error at the first line containing `needle`.
    fn error(&self, needle: &str, msg: String) -> Error {
        Error::Compile(format!("{}{msg}", self.at(needle)))
    }
}

/// Value and bounds of a model parameter in SI.
pub fn parameter_si(
    name: &str,
    p: &Parameter,
    scope: &Scope,
) -> std::result::Result<(f64, Option<(f64, f64)>), String> {
    let factor = if p.unit.is_empty() {
        1.0
    } else {
        parse_unit(&p.unit).map(|u| u.factor).unwrap_or(1.0)
    };
    let value = match &p.value {
        ParamValue::Number(v) => *v,
        ParamValue::Text(t) => eval(t, scope)?,
        _ => {
            return Err(format!(
                "parameter '{name}': expected a number or an expression"
            ))
        }
    };
    let bounds = p.bounds.map(|(lo, hi)| (lo * factor, hi * factor));
    Ok((value * factor, bounds))
}

/// Resolves the model-level parameters in declaration order; `overrides` (SI) replace
/// values by name (`--set`, calibration).
pub fn resolve_parameters(d: &Diagram, overrides: &Scope, src: &Source) -> Result<Scope> {
    let mut scope = Scope::new();
    for (name, p) in &d.parameters {
        let v = match overrides.get(name) {
            Some(v) => *v,
            None => {
                parameter_si(name, p, &scope)
                    .map_err(|e| {
                        Error::Compile(format!(
                            "{}parameter '{name}': {e}",
                            src.at(&format!("\"{name}\""))
                        ))
                    })?
                    .0
            }
        };
        scope.insert(name.clone(), v);
    }
    for name in overrides.keys() {
        if !d.parameters.contains_key(name) {
            return Err(Error::Usage(format!(
                "{}: no model parameter '{name}' to set{}",
                src.name(),
                did_you_mean(name, d.parameters.keys().map(|s| s.as_str()))
            )));
        }
    }
    Ok(scope)
}

type NetId = usize;
/// Named port nets of a (sub)diagram: its inports and its outports.
type PortNets = Vec<(String, NetId)>;

/// A signal in the flattened model.
#[derive(Clone, Debug)]
enum Net {
    Driver {
        block: usize,
    },
    Root(usize),
    /// A subsystem inport, bound when the parent wires it.
    Alias {
        target: Option<NetId>,
        path: String,
    },
}

struct FlatBlock {
    path: String,
    kind: String,
    built: Built,
    inputs: Vec<Option<NetId>>,
    outputs: Vec<NetId>,
}

enum Local {
    Prim(usize),
    Sub {
        inports: Vec<(String, NetId)>,
        outports: Vec<(String, NetId)>,
    },
}

struct Flattener<'a> {
    registry: &'a Registry,
    blocks: Vec<FlatBlock>,
    nets: Vec<Net>,
    quantity: Vec<Quantity>,
    roots: Vec<RootInput>,
    stack: Vec<PathBuf>,
}

impl<'a> Flattener<'a> {
    /// An empty flat model; the file of `src` is the first on the subsystem stack.
    fn new(registry: &'a Registry, src: &Source) -> Self {
        let mut fl = Flattener {
            registry,
            blocks: Vec::new(),
            nets: Vec::new(),
            quantity: Vec::new(),
            roots: Vec::new(),
            stack: Vec::new(),
        };
        if let Some(p) = src.path.as_ref().and_then(|p| p.canonicalize().ok()) {
            fl.stack.push(p);
        }
        fl
    }

    fn new_net(&mut self, net: Net, q: Quantity) -> NetId {
        self.nets.push(net);
        self.quantity.push(q);
        self.nets.len() - 1
    }

    fn resolve(&self, mut id: NetId) -> std::result::Result<NetId, String> {
        for _ in 0..self.nets.len() + 1 {
            match &self.nets[id] {
                Net::Alias {
                    target: Some(t), ..
                } => id = *t,
                Net::Alias { target: None, path } => {
                    return Err(format!("subsystem inport '{path}' is not connected"))
                }
                _ => return Ok(id),
            }
        }
        Err("circular subsystem port binding".into())
    }

    /// Flattens `d` under `prefix`: its inports, its blocks (subsystems recursively),
    /// its wires, its outports. Returns the nets of its inports and outports.
    fn flatten(
        &mut self,
        d: &Diagram,
        prefix: &str,
        scope: &Scope,
        src: &Source,
        root: bool,
    ) -> Result<(PortNets, PortNets)> {
        let inports = self.inports(d, prefix, src, root)?;
        let mut locals: HashMap<String, Local> = HashMap::new();
        for (name, def) in &d.blocks {
            check_block_name(d, name, src)?;
            let path = format!("{prefix}{name}");
            let local = if def.kind == "subsystem" {
                self.subsystem(name, &path, def, scope, src)?
            } else {
                self.primitive(name, path, def, scope, src)?
            };
            locals.insert(name.clone(), local);
        }
        self.wires(d, &inports, &locals, prefix, src)?;
        let outports = self.outports(d, &inports, &locals, prefix, src)?;
        Ok((inports, outports))
    }

    /// A net per inport of `d`: a root input at the top, an alias to be bound by the
    /// parent's wires inside a subsystem.
    fn inports(&mut self, d: &Diagram, prefix: &str, src: &Source, root: bool) -> Result<PortNets> {
        let mut inports: PortNets = Vec::new();
        for ip in &d.inports {
            if inports.iter().any(|(n, _)| n == &ip.name) {
                return Err(src.error(&ip.name, format!("duplicate inport '{}'", ip.name)));
            }
            let net = if root {
                let idx = self.roots.len();
                self.roots.push(RootInput {
                    name: ip.name.clone(),
                    quantity: ip.quantity,
                    slot: 0,
                    default: ip.default,
                });
                self.new_net(Net::Root(idx), ip.quantity)
            } else {
                let path = format!("{prefix}{}", ip.name);
                self.new_net(Net::Alias { target: None, path }, ip.quantity)
            };
            inports.push((ip.name.clone(), net));
        }
        Ok(inports)
    }

    /// Flattens the subsystem block `name`: loads its diagram (from its file or
    /// inline), resolves its parameters from the block's values, and recurses.
    fn subsystem(
        &mut self,
        name: &str,
        path: &str,
        def: &BlockDef,
        scope: &Scope,
        src: &Source,
    ) -> Result<Local> {
        let here = format!("\"{name}\"");
        let (child, child_src) = match (&def.file, &def.inline) {
            (Some(f), _) => {
                let p = src.dir().join(f);
                let canon = p.canonicalize().map_err(|e| {
                    let msg = format!("subsystem '{path}': file '{}' not found ({e})", p.display());
                    src.error(f, msg)
                })?;
                if self.stack.contains(&canon) {
                    let msg = format!("subsystem '{path}': '{}' includes itself", p.display());
                    return Err(src.error(f, msg));
                }
                self.stack.push(canon);
                (load_diagram(&p)?, Source::file(&p))
            }
            (None, Some(inner)) => {
                self.stack.push(PathBuf::from(format!("<inline {path}>")));
                ((**inner).clone(), src.clone())
            }
            (None, None) => {
                let msg = format!("subsystem '{path}' needs `file` or `inline`");
                return Err(src.error(&here, msg));
            }
        };
        let mut child_over = Scope::new();
        for (pn, pv) in &def.params {
            let what = format!("subsystem '{path}', parameter '{pn}'");
            let v = match pv {
                ParamValue::Number(v) => *v,
                ParamValue::Text(t) => {
                    eval(t, scope).map_err(|e| src.error(&here, format!("{what}: {e}")))?
                }
                _ => return Err(src.error(&here, format!("{what}: expected a number"))),
            };
            child_over.insert(pn.clone(), v);
        }
        let child_scope = resolve_parameters(&child, &child_over, &child_src)
            .map_err(|e| Error::Compile(format!("subsystem '{path}': {e}")))?;
        let (inports, outports) =
            self.flatten(&child, &format!("{path}/"), &child_scope, &child_src, false)?;
        self.stack.pop();
        Ok(Local::Sub { inports, outports })
    }

    /// Builds the block `name` of a registered kind and gives each output a net.
    fn primitive(
        &mut self,
        name: &str,
        path: String,
        def: &BlockDef,
        scope: &Scope,
        src: &Source,
    ) -> Result<Local> {
        let here = format!("\"{name}\"");
        let Some(kind) = self.registry.get(&def.kind) else {
            let kinds = self.registry.names().chain(["subsystem"]);
            let msg = format!(
                "block '{path}': unknown block type '{}'{}",
                def.kind,
                did_you_mean(&def.kind, kinds)
            );
            return Err(src.error(&here, msg));
        };
        let params = Params::new(&def.params, scope);
        let built = (kind.build)(&params).map_err(|e| {
            let what = match &e.param {
                Some(p) => format!(
                    "block '{path}' ({}), parameter '{p}': {}",
                    def.kind, e.message
                ),
                None => format!("block '{path}' ({}): {}", def.kind, e.message),
            };
            src.error(&here, what)
        })?;
        if let Some(bad) = params.unknown().first() {
            let known: Vec<String> = params.used().into_iter().map(|u| u.name).collect();
            let msg = format!(
                "block '{path}' ({}): unknown parameter '{bad}'{} (parameters: {})",
                def.kind,
                did_you_mean(bad, known.iter().map(|s| s.as_str())),
                known.join(", ")
            );
            return Err(src.error(&format!("\"{bad}\""), msg));
        }
        let idx = self.blocks.len();
        let outputs: Vec<NetId> = (0..built.spec.outputs.len())
            .map(|o| {
                let q = built.spec.outputs[o].quantity;
                self.new_net(Net::Driver { block: idx }, q)
            })
            .collect();
        let n_in = built.spec.inputs.len();
        self.blocks.push(FlatBlock {
            path,
            kind: def.kind.clone(),
            built,
            inputs: vec![None; n_in],
            outputs,
        });
        Ok(Local::Prim(idx))
    }

    /// Connects the wires of `d`, checking that the quantities at both ends agree.
    fn wires(
        &mut self,
        d: &Diagram,
        inports: &PortNets,
        locals: &HashMap<String, Local>,
        prefix: &str,
        src: &Source,
    ) -> Result<()> {
        for w in &d.wires {
            let from = self
                .source_net(&w.from, inports, locals, prefix)
                .map_err(|m| src.error(&format!("\"{}\"", w.from), m))?;
            for to in &w.to {
                self.connect(from, &w.from, to, locals, prefix)
                    .map_err(|m| src.error(&format!("\"{to}\""), m))?;
            }
        }
        Ok(())
    }

    /// The nets the outports of `d` read.
    fn outports(
        &self,
        d: &Diagram,
        inports: &PortNets,
        locals: &HashMap<String, Local>,
        prefix: &str,
        src: &Source,
    ) -> Result<PortNets> {
        d.outports
            .iter()
            .map(|op| {
                let net = self
                    .source_net(&op.from, inports, locals, prefix)
                    .map_err(|m| {
                        let msg = format!("outport '{}': {m}", op.name);
                        src.error(&format!("\"{}\"", op.from), msg)
                    })?;
                Ok((op.name.clone(), net))
            })
            .collect()
    }

    /// The net a wire or outport reads: `inport` or `block.output`.
    fn source_net(
        &self,
        path: &str,
        inports: &[(String, NetId)],
        locals: &HashMap<String, Local>,
        prefix: &str,
    ) -> std::result::Result<NetId, String> {
        let (blk, port) = Diagram::split_port(path);
        let Some(port) = port else {
            return find_port(inports, blk).ok_or_else(|| {
                format!(
                    "no inport '{prefix}{blk}'{}",
                    did_you_mean(blk, names(inports))
                )
            });
        };
        let wire = format!("wire from '{prefix}{path}'");
        match locals.get(blk) {
            None => Err(format!(
                "{wire}: no block '{prefix}{blk}'{}",
                did_you_mean(blk, locals.keys().map(|s| s.as_str()))
            )),
            Some(Local::Prim(b)) => {
                let fb = &self.blocks[*b];
                match fb.built.spec.output_index(port) {
                    Some(o) => Ok(fb.outputs[o]),
                    None => Err(format!(
                        "{wire}: block '{prefix}{blk}' ({}) has no output '{port}'{}",
                        fb.kind,
                        ports_hint(port, "outputs", &fb.built.spec.outputs)
                    )),
                }
            }
            Some(Local::Sub { outports, .. }) => find_port(outports, port).ok_or_else(|| {
                format!(
                    "{wire}: subsystem '{prefix}{blk}' has no outport '{port}'{}",
                    did_you_mean(port, names(outports))
                )
            }),
        }
    }

    /// Connects net `from` (read at `from_path`) to the input `to` (`block.input`).
    fn connect(
        &mut self,
        from: NetId,
        from_path: &str,
        to: &str,
        locals: &HashMap<String, Local>,
        prefix: &str,
    ) -> std::result::Result<(), String> {
        let wire = format!("wire to '{prefix}{to}'");
        let (blk, port) = Diagram::split_port(to);
        let Some(port) = port else {
            return Err(format!("{wire}: expected `block.port`"));
        };
        let q_from = self.quantity[from];
        let check_quantity = |q_to: Quantity| {
            if q_to == q_from {
                Ok(())
            } else {
                Err(format!(
                    "wire from '{prefix}{from_path}' ({q_from}) to '{prefix}{to}' ({q_to}): \
                     quantities differ"
                ))
            }
        };
        let taken = || format!("{wire}: input is already connected");
        match locals.get(blk) {
            None => Err(format!(
                "{wire}: no block '{prefix}{blk}'{}",
                did_you_mean(blk, locals.keys().map(|s| s.as_str()))
            )),
            Some(Local::Prim(b)) => {
                let fb = &mut self.blocks[*b];
                let inputs = &fb.built.spec.inputs;
                let Some(i) = fb.built.spec.input_index(port) else {
                    return Err(format!(
                        "{wire}: block '{prefix}{blk}' ({}) has no input '{port}'{}",
                        fb.kind,
                        ports_hint(port, "inputs", inputs)
                    ));
                };
                check_quantity(inputs[i].quantity)?;
                match &mut fb.inputs[i] {
                    Some(_) => Err(taken()),
                    slot @ None => {
                        *slot = Some(from);
                        Ok(())
                    }
                }
            }
            Some(Local::Sub { inports, .. }) => {
                let Some(net) = find_port(inports, port) else {
                    return Err(format!(
                        "{wire}: subsystem '{prefix}{blk}' has no inport '{port}'{}",
                        did_you_mean(port, names(inports))
                    ));
                };
                check_quantity(self.quantity[net])?;
                match &mut self.nets[net] {
                    Net::Alias {
                        target: t @ None, ..
                    } => {
                        *t = Some(from);
                        Ok(())
                    }
                    _ => Err(taken()),
                }
            }
        }
    }
}

/// A block name is non-empty, holds no '.' or '/' and is not also an inport's name.
fn check_block_name(d: &Diagram, name: &str, src: &Source) -> Result<()> {
    let here = format!("\"{name}\"");
    if name.is_empty() || name.contains('.') || name.contains('/') {
        let msg = format!("block name '{name}' must be non-empty and contain no '.' or '/'");
        return Err(src.error(&here, msg));
    }
    if d.inports.iter().any(|i| i.name == name) {
        let msg = format!("block '{name}' has the same name as an inport");
        return Err(src.error(&here, msg));
    }
    Ok(())
}

/// The net of the port called `name`.
fn find_port(ports: &[(String, NetId)], name: &str) -> Option<NetId> {
    ports.iter().find(|(n, _)| n == name).map(|(_, id)| *id)
}

fn names(ports: &[(String, NetId)]) -> impl Iterator<Item = &str> {
    ports.iter().map(|(n, _)| n.as_str())
}

/// ` (did you mean 'x'?) (outputs: a, b)` after a port `name` not among `ports`.
fn ports_hint(name: &str, what: &str, ports: &[Port]) -> String {
    let all: Vec<&str> = ports.iter().map(|p| p.name.as_str()).collect();
    format!(
        "{} ({what}: {})",
        did_you_mean(name, all.iter().copied()),
        all.join(", ")
    )
}

/// Compiles a diagram with the block kinds of `registry`.
pub fn compile(
    d: &Diagram,
    registry: &Registry,
    src: &Source,
    overrides: &Scope,
) -> Result<Compiled> {
    let scope = resolve_parameters(d, overrides, src)?;
    let mut fl = Flattener::new(registry, src);
    let (_ins, outs) = fl.flatten(d, "", &scope, src, true)?;
    let layout = Layout::of(&mut fl);
    let inputs = InputMap::of(&fl, &layout, src)?;
    let outputs = outports(&fl, outs, &layout, src)?;
    let schedule = Schedule::of(&fl.blocks, &layout, &inputs)?;
    let states = InitialStates::of(&fl.blocks, &layout);
    let info = fl.blocks.iter().map(block_info).collect();
    let (rates, every_step) = sample_rates(&fl.blocks, &schedule.block_order())?;

    let mut signals = vec![0.0; layout.signal_names.len()];
    for r in &fl.roots {
        signals[r.slot] = r.default;
    }
    let slots = layout.slots;
    let blocks_where = |has: fn(&Slot) -> bool| -> Vec<usize> {
        (0..slots.len()).filter(|&b| has(&slots[b])).collect()
    };
    let with_states = blocks_where(|s| !s.states.is_empty());
    let with_crossings = blocks_where(|s| !s.crossings.is_empty());
    let blocks: Vec<Box<dyn Block>> = fl.blocks.into_iter().map(|b| b.built.block).collect();
    let mut compiled = Compiled {
        types: crate::kernel::block_types(&blocks),
        kernel: None,
        ev: Evaluator::new(blocks, slots, inputs.slot, signals, states.d0),
        info,
        input_direct: inputs.direct,
        schedule: schedule.steps,
        loops: schedule.loops,
        signal_names: layout.signal_names,
        signal_quantity: layout.signal_quantity,
        x0: states.x0,
        state_scale: states.scale,
        state_names: states.names,
        inputs: fl.roots,
        outputs,
        n_crossings: layout.n_crossings,
        rates,
        every_step,
        with_states,
        with_crossings,
        constants: schedule.constants,
        evaluated: Evaluated::new(layout.n_states),
    };
    compiled.eval_constants();
    Ok(compiled)
}

/// Where the flat model's data lives: a slot per signal (block outputs contiguous per
/// block, then the root inports) and each block's ranges of inputs, states, discrete
/// states and event functions.
struct Layout {
    slots: Vec<Slot>,
    slot_of_net: Vec<usize>,
    signal_names: Vec<String>,
    signal_quantity: Vec<Quantity>,
    n_inputs: usize,
    n_states: usize,
    n_discrete: usize,
    n_crossings: usize,
}

impl Layout {
    /// Lays out `fl`'s blocks and gives each root inport its slot.
    fn of(fl: &mut Flattener) -> Self {
        let mut slot_of_net = vec![usize::MAX; fl.nets.len()];
        let mut signal_names = Vec::new();
        let mut signal_quantity = Vec::new();
        let mut slots = Vec::with_capacity(fl.blocks.len());
        let (mut n_x, mut n_d, mut n_g, mut n_in) = (0, 0, 0, 0);
        for b in &fl.blocks {
            let spec = &b.built.spec;
            let start = signal_names.len();
            for (o, port) in spec.outputs.iter().enumerate() {
                slot_of_net[b.outputs[o]] = signal_names.len();
                signal_names.push(format!("{}.{}", b.path, port.name));
                signal_quantity.push(port.quantity);
            }
            slots.push(Slot {
                inputs: n_in..n_in + spec.inputs.len(),
                outputs: start..signal_names.len(),
                states: n_x..n_x + spec.states.len(),
                discrete: n_d..n_d + spec.discrete_states,
                crossings: n_g..n_g + spec.zero_crossings,
            });
            n_in += spec.inputs.len();
            n_x += spec.states.len();
            n_d += spec.discrete_states;
            n_g += spec.zero_crossings;
        }
        for (id, net) in fl.nets.iter().enumerate() {
            if let Net::Root(k) = net {
                slot_of_net[id] = signal_names.len();
                fl.roots[*k].slot = signal_names.len();
                signal_names.push(fl.roots[*k].name.clone());
                signal_quantity.push(fl.roots[*k].quantity);
            }
        }
        Layout {
            slots,
            slot_of_net,
            signal_names,
            signal_quantity,
            n_inputs: n_in,
            n_states: n_x,
            n_discrete: n_d,
            n_crossings: n_g,
        }
    }
}

/// Every block input bound to the slot that drives it.
struct InputMap {
    /// The slot each input reads.
    slot: Vec<usize>,
    /// Whether each input feeds through at once (always, in a constraint block).
    direct: Vec<bool>,
    /// Per block: the blocks driving its inputs, and whether at once.
    producers: Vec<Vec<(usize, bool)>>,
}

impl InputMap {
    /// Binds every input; an unconnected one is an error.
    fn of(fl: &Flattener, layout: &Layout, src: &Source) -> Result<Self> {
        let mut map = InputMap {
            slot: Vec::with_capacity(layout.n_inputs),
            direct: Vec::with_capacity(layout.n_inputs),
            producers: vec![Vec::new(); fl.blocks.len()],
        };
        for (bi, b) in fl.blocks.iter().enumerate() {
            for (i, net) in b.inputs.iter().enumerate() {
                let port = &b.built.spec.inputs[i];
                let Some(net) = net else {
                    return Err(Error::Compile(format!(
                        "{}block '{}' ({}): input '{}' ({}) is not connected",
                        src.at(&format!("\"{}\"", b.path)),
                        b.path,
                        b.kind,
                        port.name,
                        port.quantity
                    )));
                };
                let net = fl.resolve(*net).map_err(|m| {
                    Error::Compile(format!(
                        "{}block '{}': input '{}': {m}",
                        src.at(&b.path),
                        b.path,
                        port.name
                    ))
                })?;
                let direct = port.direct || b.built.spec.constraint;
                map.slot.push(layout.slot_of_net[net]);
                map.direct.push(direct);
                if let Net::Driver { block, .. } = fl.nets[net] {
                    map.producers[bi].push((block, direct));
                }
            }
        }
        Ok(map)
    }
}

/// The root outports with the slots they read.
fn outports(
    fl: &Flattener,
    outs: PortNets,
    layout: &Layout,
    src: &Source,
) -> Result<Vec<OutSignal>> {
    outs.into_iter()
        .map(|(name, net)| {
            let net = fl
                .resolve(net)
                .map_err(|m| Error::Compile(format!("{}outport '{name}': {m}", src.name())))?;
            Ok(OutSignal {
                name,
                quantity: fl.quantity[net],
                slot: layout.slot_of_net[net],
            })
        })
        .collect()
}

/// The evaluation order: the strongly connected components of the direct-feedthrough
/// graph in topological order, each a single block or a torn algebraic loop. Constant
/// blocks leave the order: they are evaluated once.
struct Schedule {
    constants: Vec<usize>,
    steps: Vec<Step>,
    loops: Vec<AlgebraicLoop>,
}

impl Schedule {
    fn of(blocks: &[FlatBlock], layout: &Layout, inputs: &InputMap) -> Result<Self> {
        let mut g: DiGraph<usize, ()> = DiGraph::new();
        let nodes: Vec<NodeIndex> = (0..blocks.len()).map(|i| g.add_node(i)).collect();
        for (b, prods) in inputs.producers.iter().enumerate() {
            for &(p, direct) in prods {
                if direct {
                    g.update_edge(nodes[p], nodes[b], ());
                }
            }
        }
        let mut sccs = tarjan_scc(&g);
        sccs.reverse();
        let mut schedule = Schedule {
            constants: Vec::new(),
            steps: Vec::new(),
            loops: Vec::new(),
        };
        for scc in sccs {
            let members: Vec<usize> = scc.iter().map(|ni| g[*ni]).collect();
            let single = members.len() == 1;
            let b0 = members[0];
            let spec = &blocks[b0].built.spec;
            let stateless = spec.states.is_empty() && spec.discrete_states == 0;
            let continuous = spec.sample_time == SampleTime::Continuous;
            if single && spec.constant && spec.inputs.is_empty() && stateless && continuous {
                schedule.constants.push(b0);
                continue;
            }
            let self_loop = single && g.contains_edge(nodes[b0], nodes[b0]);
            if single && !self_loop && !spec.constraint {
                schedule.steps.push(Step::Block(b0));
                continue;
            }
            let lp = plan_loop(&members, &g, &nodes, blocks, layout, &inputs.slot)
                .map_err(Error::Compile)?;
            schedule.steps.push(Step::Loop(schedule.loops.len()));
            schedule.loops.push(lp);
        }
        Ok(schedule)
    }

    /// Every block in the order it is evaluated: the constants, then the steps (a
    /// loop's blocks in their order, then its torn ones).
    fn block_order(&self) -> Vec<usize> {
        let loop_blocks =
            |l: &AlgebraicLoop| -> Vec<usize> { l.order.iter().chain(&l.torn).copied().collect() };
        self.constants
            .iter()
            .copied()
            .chain(self.steps.iter().flat_map(|s| match *s {
                Step::Block(b) => vec![b],
                Step::Loop(l) => loop_blocks(&self.loops[l]),
            }))
            .collect()
    }
}

/// The initial continuous and discrete states, with the names and typical scales of
/// the continuous ones.
struct InitialStates {
    x0: Vec<f64>,
    d0: Vec<f64>,
    names: Vec<String>,
    scale: Vec<f64>,
}

impl InitialStates {
    fn of(blocks: &[FlatBlock], layout: &Layout) -> Self {
        let n_x = layout.n_states;
        let mut states = InitialStates {
            x0: vec![0.0; n_x],
            d0: vec![0.0; layout.n_discrete],
            names: Vec::with_capacity(n_x),
            scale: Vec::with_capacity(n_x),
        };
        for (b, s) in blocks.iter().zip(&layout.slots) {
            b.built.block.init(
                &mut states.x0[s.states.clone()],
                &mut states.d0[s.discrete.clone()],
            );
            for st in &b.built.spec.states {
                states.names.push(format!("{}.{}", b.path, st.name));
                states.scale.push(st.quantity.typical_scale());
            }
        }
        states
    }
}

fn block_info(b: &FlatBlock) -> BlockInfo {
    let spec = &b.built.spec;
    BlockInfo {
        path: b.path.clone(),
        kind: b.kind.clone(),
        input_names: spec.inputs.iter().map(|p| p.name.clone()).collect(),
        output_names: spec.outputs.iter().map(|p| p.name.clone()).collect(),
        state_names: spec.states.iter().map(|p| p.name.clone()).collect(),
        sample_time: spec.sample_time,
        warnings: spec.warnings.clone(),
    }
}

/// The discrete sample periods (sorted, equal ones merged) with their blocks, and the
/// blocks that run once per accepted step, each in evaluation `order`.
type Rates = (Vec<(f64, Vec<usize>)>, Vec<usize>);

fn sample_rates(blocks: &[FlatBlock], order: &[usize]) -> Result<Rates> {
    let mut rates: Vec<(f64, Vec<usize>)> = Vec::new();
    let mut every_step = Vec::new();
    for &bi in order {
        match blocks[bi].built.spec.sample_time {
            SampleTime::Discrete(p) => {
                if !(p > 0.0 && p.is_finite()) {
                    return Err(Error::Compile(format!(
                        "block '{}': sample time must be > 0, got {p}",
                        blocks[bi].path
                    )));
                }
                match rates.iter_mut().find(|r| (r.0 - p).abs() <= 1e-12 * p) {
                    Some(r) => r.1.push(bi),
                    None => rates.push((p, vec![bi])),
                }
            }
            SampleTime::EveryStep => every_step.push(bi),
            SampleTime::Continuous => {}
        }
    }
    rates.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok((rates, every_step))
}

/// Chooses the unknowns of a loop (tearing): constraint blocks always, then greedily
/// the block with the most loop consumers until the rest is acyclic.
fn plan_loop(
    members: &[usize],
    g: &DiGraph<usize, ()>,
    nodes: &[NodeIndex],
    blocks: &[FlatBlock],
    layout: &Layout,
    input_map: &[usize],
) -> std::result::Result<AlgebraicLoop, String> {
    let in_loop = |b: usize| members.contains(&b);
    let mut torn: Vec<usize> = members
        .iter()
        .copied()
        .filter(|&b| blocks[b].built.spec.constraint)
        .collect();
    loop {
        let rest: Vec<usize> = members
            .iter()
            .copied()
            .filter(|b| !torn.contains(b))
            .collect();
        let mut sub: DiGraph<usize, ()> = DiGraph::new();
        let idx: HashMap<usize, NodeIndex> = rest.iter().map(|&b| (b, sub.add_node(b))).collect();
        for &b in &rest {
            for nb in g.neighbors(nodes[b]) {
                let c = g[nb];
                if let Some(&ci) = idx.get(&c) {
                    sub.update_edge(idx[&b], ci, ());
                }
            }
        }
        match toposort(&sub, None) {
            Ok(order) => {
                let order: Vec<usize> = order.into_iter().map(|ni| sub[ni]).collect();
                let mut unknowns = Vec::new();
                let mut scale = Vec::new();
                let mut residual_scale = Vec::new();
                let mut constraint = Vec::new();
                for &b in &torn {
                    let s = &layout.slots[b];
                    let is_c = blocks[b].built.spec.constraint;
                    if is_c && s.inputs.is_empty() {
                        return Err(format!(
                            "block '{}': a constraint block needs inputs",
                            blocks[b].path
                        ));
                    }
                    constraint.push(is_c);
                    for (j, slot) in s.outputs.clone().enumerate() {
                        unknowns.push(slot);
                        let q = layout.signal_quantity[slot].typical_scale();
                        scale.push(q);
                        residual_scale.push(if is_c {
                            let i = s.inputs.start + j.min(s.inputs.len() - 1);
                            layout.signal_quantity[input_map[i]].typical_scale()
                        } else {
                            q
                        });
                    }
                }
                let names = members
                    .iter()
                    .map(|&b| blocks[b].path.as_str())
                    .collect::<Vec<_>>()
                    .join(" -> ");
                return Ok(AlgebraicLoop {
                    work: Newton::new(unknowns.len()),
                    order,
                    torn,
                    constraint,
                    unknowns,
                    scale,
                    residual_scale,
                    names,
                });
            }
            Err(cycle) => {
                let start = sub[cycle.node_id()];
                // tear the block in this cycle's component with the most loop consumers
                let comp = tarjan_scc(&sub)
                    .into_iter()
                    .find(|c| c.iter().any(|n| sub[*n] == start))
                    .unwrap_or_default();
                let best = comp
                    .iter()
                    .map(|n| sub[*n])
                    .max_by_key(|&b| g.neighbors(nodes[b]).filter(|nb| in_loop(g[*nb])).count())
                    .unwrap_or(start);
                torn.push(best);
            }
        }
    }
}
