//! From a [`Diagram`] to a [`Compiled`] model: resolve parameters, build blocks,
//! flatten subsystems, type-check wires, order blocks by direct feedthrough and find
//! the algebraic loops (strongly connected components of the feedthrough graph).
//! Every error names the file, the block path and the port.

use crate::algebraic_loop::Newton;
use crate::block::{Block, Built, SampleTime};
use crate::compiled::{
    AlgebraicLoop, BlockInfo, Compiled, Evaluated, OutSignal, RootInput, Slot, Step,
};
use crate::diagram::{Diagram, ParamValue, Parameter};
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
        if let (Some((lo, hi)), true) = (p.bounds, overrides.contains_key(name)) {
            let _ = (lo, hi); // bounds are a calibration aid; explicit overrides may leave them
        }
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

impl Flattener<'_> {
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

    /// Flattens `d` under `prefix`; returns the nets of its inports and outports.
    fn flatten(
        &mut self,
        d: &Diagram,
        prefix: &str,
        scope: &Scope,
        src: &Source,
        root: bool,
    ) -> Result<(PortNets, PortNets)> {
        let cerr = |needle: &str, msg: String| Error::Compile(format!("{}{msg}", src.at(needle)));
        let mut inports = Vec::new();
        for (k, ip) in d.inports.iter().enumerate() {
            if inports.iter().any(|(n, _): &(String, NetId)| n == &ip.name) {
                return Err(cerr(&ip.name, format!("duplicate inport '{}'", ip.name)));
            }
            let net = if root {
                let idx = self.roots.len();
                self.roots.push(RootInput {
                    name: ip.name.clone(),
                    quantity: ip.quantity,
                    slot: 0,
                    default: ip.default,
                });
                let _ = k;
                self.new_net(Net::Root(idx), ip.quantity)
            } else {
                self.new_net(
                    Net::Alias {
                        target: None,
                        path: format!("{prefix}{}", ip.name),
                    },
                    ip.quantity,
                )
            };
            inports.push((ip.name.clone(), net));
        }
        let mut locals: HashMap<String, Local> = HashMap::new();
        for (name, def) in &d.blocks {
            if name.is_empty() || name.contains('.') || name.contains('/') {
                return Err(cerr(
                    &format!("\"{name}\""),
                    format!("block name '{name}' must be non-empty and contain no '.' or '/'"),
                ));
            }
            if d.inports.iter().any(|i| &i.name == name) {
                return Err(cerr(
                    &format!("\"{name}\""),
                    format!("block '{name}' has the same name as an inport"),
                ));
            }
            let path = format!("{prefix}{name}");
            if def.kind == "subsystem" {
                let (child, child_src) = match (&def.file, &def.inline) {
                    (Some(f), _) => {
                        let p = src.dir().join(f);
                        let canon = p.canonicalize().map_err(|e| {
                            cerr(
                                f,
                                format!(
                                    "subsystem '{path}': file '{}' not found ({e})",
                                    p.display()
                                ),
                            )
                        })?;
                        if self.stack.contains(&canon) {
                            return Err(cerr(
                                f,
                                format!("subsystem '{path}': '{}' includes itself", p.display()),
                            ));
                        }
                        self.stack.push(canon);
                        (load_diagram(&p)?, Source::file(&p))
                    }
                    (None, Some(inner)) => {
                        self.stack.push(PathBuf::from(format!("<inline {path}>")));
                        ((**inner).clone(), src.clone())
                    }
                    (None, None) => {
                        return Err(cerr(
                            &format!("\"{name}\""),
                            format!("subsystem '{path}' needs `file` or `inline`"),
                        ))
                    }
                };
                let mut child_over = Scope::new();
                for (pn, pv) in &def.params {
                    let v = match pv {
                        ParamValue::Number(v) => *v,
                        ParamValue::Text(t) => eval(t, scope).map_err(|e| {
                            cerr(
                                &format!("\"{name}\""),
                                format!("subsystem '{path}', parameter '{pn}': {e}"),
                            )
                        })?,
                        _ => {
                            return Err(cerr(
                                &format!("\"{name}\""),
                                format!("subsystem '{path}', parameter '{pn}': expected a number"),
                            ))
                        }
                    };
                    child_over.insert(pn.clone(), v);
                }
                let child_scope = resolve_parameters(&child, &child_over, &child_src)
                    .map_err(|e| Error::Compile(format!("subsystem '{path}': {e}")))?;
                let (ins, outs) =
                    self.flatten(&child, &format!("{path}/"), &child_scope, &child_src, false)?;
                self.stack.pop();
                locals.insert(
                    name.clone(),
                    Local::Sub {
                        inports: ins,
                        outports: outs,
                    },
                );
                continue;
            }
            let Some(kind) = self.registry.get(&def.kind) else {
                return Err(cerr(
                    &format!("\"{name}\""),
                    format!(
                        "block '{path}': unknown block type '{}'{}",
                        def.kind,
                        did_you_mean(&def.kind, self.registry.names().chain(["subsystem"]))
                    ),
                ));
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
                cerr(&format!("\"{name}\""), what)
            })?;
            if let Some(bad) = params.unknown().first() {
                let known: Vec<String> = params.used().into_iter().map(|u| u.name).collect();
                return Err(cerr(
                    &format!("\"{bad}\""),
                    format!(
                        "block '{path}' ({}): unknown parameter '{bad}'{} (parameters: {})",
                        def.kind,
                        did_you_mean(bad, known.iter().map(|s| s.as_str())),
                        known.join(", ")
                    ),
                ));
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
            locals.insert(name.clone(), Local::Prim(idx));
        }

        // Wires
        for w in &d.wires {
            let here = format!("\"{}\"", w.from);
            let from = self
                .source_net(&w.from, &inports, &locals, prefix)
                .map_err(|m| cerr(&here, m))?;
            for to in &w.to {
                let at = format!("\"{to}\"");
                self.connect(from, &w.from, to, &locals, prefix)
                    .map_err(|m| cerr(&at, m))?;
            }
        }
        let mut outports = Vec::new();
        for op in &d.outports {
            let net = self
                .source_net(&op.from, &inports, &locals, prefix)
                .map_err(|m| {
                    cerr(
                        &format!("\"{}\"", op.from),
                        format!("outport '{}': {m}", op.name),
                    )
                })?;
            outports.push((op.name.clone(), net));
        }
        Ok((inports, outports))
    }

    fn source_net(
        &self,
        path: &str,
        inports: &[(String, NetId)],
        locals: &HashMap<String, Local>,
        prefix: &str,
    ) -> std::result::Result<NetId, String> {
        let (blk, port) = Diagram::split_port(path);
        let Some(port) = port else {
            return inports
                .iter()
                .find(|(n, _)| n == blk)
                .map(|(_, id)| *id)
                .ok_or_else(|| {
                    format!(
                        "no inport '{prefix}{blk}'{}",
                        did_you_mean(blk, inports.iter().map(|(n, _)| n.as_str()))
                    )
                });
        };
        match locals.get(blk) {
            None => Err(format!("wire from '{prefix}{path}': no block '{prefix}{blk}'{}", did_you_mean(blk, locals.keys().map(|s| s.as_str())))),
            Some(Local::Prim(b)) => {
                let spec = &self.blocks[*b].built.spec;
                match spec.output_index(port) {
                    Some(o) => Ok(self.blocks[*b].outputs[o]),
                    None => Err(format!(
                        "wire from '{prefix}{path}': block '{prefix}{blk}' ({}) has no output '{port}'{} (outputs: {})",
                        self.blocks[*b].kind,
                        did_you_mean(port, spec.outputs.iter().map(|p| p.name.as_str())),
                        spec.outputs.iter().map(|p| p.name.as_str()).collect::<Vec<_>>().join(", ")
                    )),
                }
            }
            Some(Local::Sub { outports, .. }) => outports.iter().find(|(n, _)| n == port).map(|(_, id)| *id).ok_or_else(|| {
                format!("wire from '{prefix}{path}': subsystem '{prefix}{blk}' has no outport '{port}'{}", did_you_mean(port, outports.iter().map(|(n, _)| n.as_str())))
            }),
        }
    }

    fn connect(
        &mut self,
        from: NetId,
        from_path: &str,
        to: &str,
        locals: &HashMap<String, Local>,
        prefix: &str,
    ) -> std::result::Result<(), String> {
        let (blk, port) = Diagram::split_port(to);
        let Some(port) = port else {
            return Err(format!("wire to '{prefix}{to}': expected `block.port`"));
        };
        let q_from = self.quantity[from];
        let mismatch = |q_to: Quantity| {
            format!("wire from '{prefix}{from_path}' ({q_from}) to '{prefix}{to}' ({q_to}): quantities differ")
        };
        match locals.get(blk) {
            None => Err(format!(
                "wire to '{prefix}{to}': no block '{prefix}{blk}'{}",
                did_you_mean(blk, locals.keys().map(|s| s.as_str()))
            )),
            Some(Local::Prim(b)) => {
                let fb = &self.blocks[*b];
                let Some(i) = fb.built.spec.input_index(port) else {
                    return Err(format!(
                        "wire to '{prefix}{to}': block '{prefix}{blk}' ({}) has no input '{port}'{} (inputs: {})",
                        fb.kind,
                        did_you_mean(port, fb.built.spec.inputs.iter().map(|p| p.name.as_str())),
                        fb.built.spec.inputs.iter().map(|p| p.name.as_str()).collect::<Vec<_>>().join(", ")
                    ));
                };
                let q_to = fb.built.spec.inputs[i].quantity;
                if q_to != q_from {
                    return Err(mismatch(q_to));
                }
                if fb.inputs[i].is_some() {
                    return Err(format!(
                        "wire to '{prefix}{to}': input is already connected"
                    ));
                }
                self.blocks[*b].inputs[i] = Some(from);
                Ok(())
            }
            Some(Local::Sub { inports, .. }) => {
                let Some((_, net)) = inports.iter().find(|(n, _)| n == port) else {
                    return Err(format!("wire to '{prefix}{to}': subsystem '{prefix}{blk}' has no inport '{port}'{}", did_you_mean(port, inports.iter().map(|(n, _)| n.as_str()))));
                };
                let q_to = self.quantity[*net];
                if q_to != q_from {
                    return Err(mismatch(q_to));
                }
                match &mut self.nets[*net] {
                    Net::Alias {
                        target: t @ None, ..
                    } => {
                        *t = Some(from);
                        Ok(())
                    }
                    _ => Err(format!(
                        "wire to '{prefix}{to}': input is already connected"
                    )),
                }
            }
        }
    }
}

/// Compiles a diagram with the block kinds of `registry`.
pub fn compile(
    d: &Diagram,
    registry: &Registry,
    src: &Source,
    overrides: &Scope,
) -> Result<Compiled> {
    let scope = resolve_parameters(d, overrides, src)?;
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
    let (_ins, outs) = fl.flatten(d, "", &scope, src, true)?;

    // Signal slots: block outputs contiguous per block, then root inports.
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

    // Inputs: every one connected, mapped to its driving slot.
    let mut input_map = Vec::with_capacity(n_in);
    let mut input_direct = Vec::with_capacity(n_in);
    let mut producer: Vec<Vec<(usize, bool)>> = vec![Vec::new(); fl.blocks.len()];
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
            input_map.push(slot_of_net[net]);
            input_direct.push(port.direct || b.built.spec.constraint);
            if let Net::Driver { block, .. } = fl.nets[net] {
                producer[bi].push((block, port.direct || b.built.spec.constraint));
            }
        }
    }
    let mut outputs = Vec::new();
    for (name, net) in outs {
        let net = fl
            .resolve(net)
            .map_err(|m| Error::Compile(format!("{}outport '{name}': {m}", src.name())))?;
        outputs.push(OutSignal {
            name,
            quantity: fl.quantity[net],
            slot: slot_of_net[net],
        });
    }

    // Evaluation order and algebraic loops.
    let n = fl.blocks.len();
    let mut g: DiGraph<usize, ()> = DiGraph::new();
    let nodes: Vec<NodeIndex> = (0..n).map(|i| g.add_node(i)).collect();
    for (b, prods) in producer.iter().enumerate() {
        for &(p, direct) in prods {
            if direct {
                g.update_edge(nodes[p], nodes[b], ());
            }
        }
    }
    let mut sccs = tarjan_scc(&g);
    sccs.reverse();
    let mut schedule = Vec::new();
    let mut constants = Vec::new();
    let mut loops = Vec::new();
    for scc in sccs {
        let members: Vec<usize> = scc.iter().map(|ni| g[*ni]).collect();
        let single = members.len() == 1;
        let b0 = members[0];
        let spec = &fl.blocks[b0].built.spec;
        let stateless = spec.states.is_empty() && spec.discrete_states == 0;
        let continuous = spec.sample_time == SampleTime::Continuous;
        if single && spec.constant && spec.inputs.is_empty() && stateless && continuous {
            constants.push(b0);
            continue;
        }
        let self_loop = single && g.contains_edge(nodes[b0], nodes[b0]);
        if single && !self_loop && !spec.constraint {
            schedule.push(Step::Block(b0));
            continue;
        }
        let lp = plan_loop(
            &members,
            &g,
            &nodes,
            &fl.blocks,
            &slots,
            &signal_quantity,
            &input_map,
        )
        .map_err(Error::Compile)?;
        schedule.push(Step::Loop(loops.len()));
        loops.push(lp);
    }

    let mut x0 = vec![0.0; n_x];
    let mut d0 = vec![0.0; n_d];
    let mut state_names = Vec::with_capacity(n_x);
    let mut state_scale = Vec::with_capacity(n_x);
    let mut rates: Vec<(f64, Vec<usize>)> = Vec::new();
    let mut every_step = Vec::new();
    let mut info = Vec::with_capacity(n);
    let order: Vec<usize> = constants
        .iter()
        .copied()
        .chain(schedule.iter().flat_map(|s| {
            match *s {
                Step::Block(b) => vec![b],
                Step::Loop(l) => loops[l]
                    .order
                    .iter()
                    .chain(&loops[l].torn)
                    .copied()
                    .collect(),
            }
        }))
        .collect();
    for (bi, b) in fl.blocks.iter().enumerate() {
        let spec = &b.built.spec;
        let s = &slots[bi];
        b.built
            .block
            .init(&mut x0[s.states.clone()], &mut d0[s.discrete.clone()]);
        for st in &spec.states {
            state_names.push(format!("{}.{}", b.path, st.name));
            state_scale.push(st.quantity.typical_scale());
        }
        info.push(BlockInfo {
            path: b.path.clone(),
            kind: b.kind.clone(),
            input_names: spec.inputs.iter().map(|p| p.name.clone()).collect(),
            output_names: spec.outputs.iter().map(|p| p.name.clone()).collect(),
            state_names: spec.states.iter().map(|p| p.name.clone()).collect(),
            sample_time: spec.sample_time,
        });
    }
    for &bi in &order {
        match fl.blocks[bi].built.spec.sample_time {
            SampleTime::Discrete(p) => {
                if !(p > 0.0 && p.is_finite()) {
                    return Err(Error::Compile(format!(
                        "block '{}': sample time must be > 0, got {p}",
                        fl.blocks[bi].path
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
    let mut signals = vec![0.0; signal_names.len()];
    for r in &fl.roots {
        signals[r.slot] = r.default;
    }
    let blocks_where = |has: fn(&Slot) -> bool| -> Vec<usize> {
        (0..slots.len()).filter(|&b| has(&slots[b])).collect()
    };
    let with_states = blocks_where(|s| !s.states.is_empty());
    let with_crossings = blocks_where(|s| !s.crossings.is_empty());
    let blocks: Vec<Box<dyn Block>> = fl.blocks.into_iter().map(|b| b.built.block).collect();
    let mut compiled = Compiled {
        types: crate::kernel::block_types(&blocks),
        kernel: None,
        ev: Evaluator::new(blocks, slots, input_map, signals, d0),
        info,
        input_direct,
        schedule,
        loops,
        signal_names,
        signal_quantity,
        x0,
        state_scale,
        state_names,
        inputs: fl.roots,
        outputs,
        n_crossings: n_g,
        rates,
        every_step,
        with_states,
        with_crossings,
        constants,
        evaluated: Evaluated::new(n_x),
    };
    compiled.eval_constants();
    Ok(compiled)
}

/// Chooses the unknowns of a loop (tearing): constraint blocks always, then greedily
/// the block with the most loop consumers until the rest is acyclic.
fn plan_loop(
    members: &[usize],
    g: &DiGraph<usize, ()>,
    nodes: &[NodeIndex],
    blocks: &[FlatBlock],
    slots: &[Slot],
    signal_quantity: &[Quantity],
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
                    let s = &slots[b];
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
                        let q = signal_quantity[slot].typical_scale();
                        scale.push(q);
                        residual_scale.push(if is_c {
                            signal_quantity[input_map[s.inputs.start + j.min(s.inputs.len() - 1)]]
                                .typical_scale()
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
