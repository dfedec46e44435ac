//! The `fmu` block: a co-simulation FMU (FMI 3.0) inside a Servoscope model. Its inputs
//! and outputs become typed ports (quantities from their units); it is a discrete block
//! stepped every `step` seconds: at each hit it takes its inputs, gives the outputs
//! there and advances the FMU to the next hit, holding the outputs in between.
//!
//! Parameters: `file` (the .fmu, relative to the working directory), `step` (s, default
//! the FMU's default step size) and any of the FMU's parameters by name (SI).

use crate::archive::{read_fmu, FmuArchive, FmuDescription, FmuVariable};
use crate::description::FmiVersion;
use servoscope_engine::block::{Block, BlockSpec, Built};
use servoscope_engine::params::{ParamError, ParamResult, Params};
use servoscope_engine::registry::{BlockKind, Registry};
use servoscope_engine::Quantity;
use std::collections::HashMap;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock, Weak};

/// The block library with the `fmu` block (co-simulation FMUs as blocks): what the
/// front ends load models with.
pub fn full_registry() -> Registry {
    let mut r = servoscope_blocks::registry();
    register(&mut r);
    r
}

/// Adds the `fmu` block kind to a registry.
pub fn register(r: &mut Registry) {
    r.add(BlockKind {
        name: "fmu",
        category: "co-simulation",
        summary: "a co-simulation FMU (FMI 3.0) stepped at a fixed communication step",
        build,
    });
}

/// The ports an FMU gives a block: (name, quantity, value reference) per input and
/// output. Fails on a variable no port can carry.
pub fn block_ports(d: &FmuDescription) -> Result<(Vec<Port>, Vec<Port>), String> {
    let ports = |causality: &str| -> Result<Vec<Port>, String> {
        d.with_causality(causality)
            .map(|v| port(v, causality))
            .collect()
    };
    Ok((ports("input")?, ports("output")?))
}

#[derive(Clone, Debug, PartialEq)]
pub struct Port {
    pub name: String,
    pub quantity: Quantity,
    pub value_reference: u32,
}

fn port(v: &FmuVariable, causality: &str) -> Result<Port, String> {
    if !v.is_float() {
        return Err(format!(
            "{causality} '{}' is a {} variable; only Float64/Real ports are supported",
            v.name, v.type_name
        ));
    }
    let quantity = v.quantity().ok_or_else(|| {
        format!(
            "{causality} '{}' has unit '{}', which no Servoscope quantity carries",
            v.name,
            v.unit.as_deref().unwrap_or_default()
        )
    })?;
    Ok(Port {
        name: v.name.clone(),
        quantity,
        value_reference: v.value_reference,
    })
}

fn build(p: &Params) -> ParamResult<Built> {
    let file = p.text("file", "", "the .fmu file to run (FMI 3.0 co-simulation)")?;
    if file.is_empty() {
        return Err(ParamError::new("file", "name the .fmu to run"));
    }
    let fmu = read_fmu(Path::new(&file)).map_err(|e| ParamError::new("file", e.to_string()))?;
    let d = &fmu.description;
    if d.version != FmiVersion::V3 {
        return Err(ParamError::new(
            "file",
            format!(
                "{file}: FMI {} FMUs cannot run as blocks yet; export or convert it to FMI 3.0",
                d.version.number()
            ),
        ));
    }
    let (inputs, outputs) =
        block_ports(d).map_err(|e| ParamError::new("file", format!("{file}: {e}")))?;
    let step = p.positive(
        "step",
        d.step_size.unwrap_or(0.0),
        "s",
        "communication step (default: the FMU's own)",
    )?;
    let mut starts = Vec::new();
    for v in d.with_causality("parameter").filter(|v| v.is_float()) {
        if p.has(&v.name) {
            let unit = v.unit.as_deref().unwrap_or_default();
            let value = p.number(&v.name, 0.0, unit, "parameter of the FMU")?;
            starts.push((v.value_reference, value));
        }
    }
    let running = Running::start(&fmu, &starts)
        .map_err(|e| ParamError::new("file", format!("{file}: {e}")))?;
    let mut spec = BlockSpec::new()
        .sampled(step)
        .discrete_states(outputs.len());
    for i in &inputs {
        spec = spec.input_lagged(i.name.clone(), i.quantity, "input of the FMU");
    }
    for o in &outputs {
        spec = spec.output(o.name.clone(), o.quantity, "output of the FMU");
    }
    Ok(Built::new(
        spec,
        FmuBlock {
            running,
            step,
            inputs: inputs.iter().map(|i| i.value_reference).collect(),
            outputs: outputs.iter().map(|o| o.value_reference).collect(),
        },
    ))
}

/// The block: a running FMU instance and its port value references.
struct FmuBlock {
    running: Running,
    step: f64,
    inputs: Vec<u32>,
    outputs: Vec<u32>,
}

impl Block for FmuBlock {
    fn outputs(&self, io: &servoscope_engine::Io, y: &mut [f64]) {
        y.copy_from_slice(io.d);
    }
    fn update(&mut self, t: f64, u: &[f64], _x: &mut [f64], d: &mut [f64]) {
        let result = (|| {
            if !self.running.initialised {
                self.running.initialise(t, &self.inputs, u)?;
            }
            self.running.set(&self.inputs, u)?;
            self.running.get(&self.outputs, d)?;
            self.running.do_step(t, self.step)
        })();
        if let Err(e) = result {
            // The block cannot return an error: its outputs become NaN and the engine
            // stops the run naming the block; the FMU's own message goes to stderr.
            eprintln!("servoscope: fmu '{}': {e}", self.running.name);
            d.fill(f64::NAN);
        }
    }
}

type Instance = *mut c_void;
type LogMessage = unsafe extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char);

/// The FMI 3 functions the importer calls.
struct Api {
    instantiate: unsafe extern "C" fn(
        *const c_char,
        *const c_char,
        *const c_char,
        bool,
        bool,
        bool,
        bool,
        *const u32,
        usize,
        *mut c_void,
        Option<LogMessage>,
        *mut c_void,
    ) -> Instance,
    enter_initialization: unsafe extern "C" fn(Instance, bool, f64, f64, bool, f64) -> c_int,
    exit_initialization: unsafe extern "C" fn(Instance) -> c_int,
    set_float64: unsafe extern "C" fn(Instance, *const u32, usize, *const f64, usize) -> c_int,
    get_float64: unsafe extern "C" fn(Instance, *const u32, usize, *mut f64, usize) -> c_int,
    do_step: unsafe extern "C" fn(
        Instance,
        f64,
        f64,
        bool,
        *mut bool,
        *mut bool,
        *mut bool,
        *mut f64,
    ) -> c_int,
    terminate: unsafe extern "C" fn(Instance) -> c_int,
    free_instance: unsafe extern "C" fn(Instance),
}

/// An FMU unpacked into a temporary folder with its library loaded. Shared by every
/// block running the same file; removed when the last one is dropped.
struct Unpacked {
    api: Api,
    resources: CString,
    _library: libloading::Library,
    _dir: tempfile::TempDir,
}

/// One FMU instance (the block runs it from one thread at a time).
struct Running {
    name: String,
    unpacked: Arc<Unpacked>,
    instance: Instance,
    initialised: bool,
}

// SAFETY: the instance is owned by one block and only used through `&mut self`.
unsafe impl Send for Running {}

impl Running {
    fn start(fmu: &FmuArchive, starts: &[(u32, f64)]) -> Result<Running, String> {
        let unpacked = unpacked(fmu)?;
        let d = &fmu.description;
        let name = CString::new(d.model_name.as_str()).unwrap_or_default();
        let token = CString::new(d.token.as_str()).map_err(|e| e.to_string())?;
        // SAFETY: the FMI 3 signature, with strings that outlive the call.
        let instance = unsafe {
            (unpacked.api.instantiate)(
                name.as_ptr(),
                token.as_ptr(),
                unpacked.resources.as_ptr(),
                false,
                false,
                false,
                false,
                std::ptr::null(),
                0,
                std::ptr::null_mut(),
                Some(log_message),
                std::ptr::null_mut(),
            )
        };
        if instance.is_null() {
            return Err("the FMU refused to instantiate (its message is above)".into());
        }
        let running = Running {
            name: d.model_name.clone(),
            unpacked,
            instance,
            initialised: false,
        };
        for (vr, v) in starts {
            running.set(&[*vr], &[*v])?;
        }
        Ok(running)
    }

    fn initialise(&mut self, t: f64, vrs: &[u32], u: &[f64]) -> Result<(), String> {
        let api = &self.unpacked.api;
        // SAFETY: a live instance of this library.
        check("fmi3EnterInitializationMode", unsafe {
            (api.enter_initialization)(self.instance, false, 0.0, t, false, 0.0)
        })?;
        self.set(vrs, u)?;
        // SAFETY: as above.
        check("fmi3ExitInitializationMode", unsafe {
            (api.exit_initialization)(self.instance)
        })?;
        self.initialised = true;
        Ok(())
    }

    fn set(&self, vrs: &[u32], values: &[f64]) -> Result<(), String> {
        // SAFETY: arrays of the lengths passed.
        check("fmi3SetFloat64", unsafe {
            (self.unpacked.api.set_float64)(
                self.instance,
                vrs.as_ptr(),
                vrs.len(),
                values.as_ptr(),
                values.len(),
            )
        })
    }

    fn get(&self, vrs: &[u32], values: &mut [f64]) -> Result<(), String> {
        // SAFETY: arrays of the lengths passed.
        check("fmi3GetFloat64", unsafe {
            (self.unpacked.api.get_float64)(
                self.instance,
                vrs.as_ptr(),
                vrs.len(),
                values.as_mut_ptr(),
                values.len(),
            )
        })
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), String> {
        let (mut event, mut terminate, mut early, mut last) = (false, false, false, t);
        // SAFETY: a live instance; out-pointers to locals.
        check("fmi3DoStep", unsafe {
            (self.unpacked.api.do_step)(
                self.instance,
                t,
                h,
                true,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            )
        })?;
        if terminate {
            return Err(format!(
                "the FMU asked to end the simulation at t = {last} s"
            ));
        }
        Ok(())
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        let api = &self.unpacked.api;
        // SAFETY: the instance is live and freed once, here.
        unsafe {
            if self.initialised {
                (api.terminate)(self.instance);
            }
            (api.free_instance)(self.instance);
        }
    }
}

fn check(function: &str, status: c_int) -> Result<(), String> {
    match status {
        0 | 1 => Ok(()),
        s => Err(format!(
            "{function} returned status {s} (its message is above)"
        )),
    }
}

unsafe extern "C" fn log_message(
    _env: *mut c_void,
    _status: c_int,
    _category: *const c_char,
    message: *const c_char,
) {
    if !message.is_null() {
        // SAFETY: the FMU passes a NUL-terminated message.
        let m = unsafe { CStr::from_ptr(message) }.to_string_lossy();
        eprintln!("servoscope: fmu: {m}");
    }
}

/// The unpacked FMU of `fmu`'s file, shared while any block uses it.
fn unpacked(fmu: &FmuArchive) -> Result<Arc<Unpacked>, String> {
    static CACHE: OnceLock<Mutex<HashMap<PathBuf, Weak<Unpacked>>>> = OnceLock::new();
    let key = fmu.path.canonicalize().unwrap_or_else(|_| fmu.path.clone());
    let mut cache = CACHE
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    if let Some(u) = cache.get(&key).and_then(Weak::upgrade) {
        return Ok(u);
    }
    let u = Arc::new(unpack(fmu)?);
    cache.insert(key, Arc::downgrade(&u));
    Ok(u)
}

fn unpack(fmu: &FmuArchive) -> Result<Unpacked, String> {
    let dir = tempfile::Builder::new()
        .prefix("servoscope-fmu-")
        .tempdir()
        .map_err(|e| format!("cannot make a folder to unpack into: {e}"))?;
    let file = std::fs::File::open(&fmu.path).map_err(|e| e.to_string())?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| e.to_string())?;
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).map_err(|e| e.to_string())?;
        // Entries that would land outside the folder are skipped.
        let Some(rel) = entry.enclosed_name() else {
            continue;
        };
        let out = dir.path().join(&rel);
        if entry.is_dir() {
            std::fs::create_dir_all(&out).map_err(|e| e.to_string())?;
            continue;
        }
        if let Some(parent) = out.parent() {
            std::fs::create_dir_all(parent).map_err(|e| e.to_string())?;
        }
        let mut bytes = Vec::new();
        entry
            .read_to_end(&mut bytes)
            .map_err(|e| format!("{}: {e}", rel.display()))?;
        std::fs::write(&out, bytes).map_err(|e| e.to_string())?;
    }
    let lib_path = dir.path().join(fmu.description.binary_path());
    // SAFETY: loading runs the library's initialisers; an FMU's binary is trusted code
    // as soon as the user asks to run it.
    let library = unsafe { libloading::Library::new(&lib_path) }
        .map_err(|e| format!("cannot load {}: {e}", fmu.description.binary_path()))?;
    let api = load_api(&library)?;
    let resources = format!("{}/resources/", dir.path().display());
    Ok(Unpacked {
        api,
        resources: CString::new(resources).map_err(|e| e.to_string())?,
        _library: library,
        _dir: dir,
    })
}

fn load_api(lib: &libloading::Library) -> Result<Api, String> {
    /// A function of the library, copied out (the library outlives it in `Unpacked`).
    fn sym<T: Copy>(lib: &libloading::Library, name: &str) -> Result<T, String> {
        // SAFETY: the caller's type is the FMI 3 signature of `name`.
        unsafe { lib.get::<T>(name.as_bytes()) }
            .map(|s| *s)
            .map_err(|_| format!("the FMU's binary has no {name}"))
    }
    Ok(Api {
        instantiate: sym(lib, "fmi3InstantiateCoSimulation")?,
        enter_initialization: sym(lib, "fmi3EnterInitializationMode")?,
        exit_initialization: sym(lib, "fmi3ExitInitializationMode")?,
        set_float64: sym(lib, "fmi3SetFloat64")?,
        get_float64: sym(lib, "fmi3GetFloat64")?,
        do_step: sym(lib, "fmi3DoStep")?,
        terminate: sym(lib, "fmi3Terminate")?,
        free_instance: sym(lib, "fmi3FreeInstance")?,
    })
}
