//! The FMI 2.0 C interface (co-simulation), declared after the standard's
//! `fmi2FunctionTypes.h`. The same instance serves both versions; FMI 2's booleans are
//! C ints and its resource location is a `file:` URI.
// The entry points take raw pointers because the C interface does; each is checked
// for null before use.
#![allow(
    non_snake_case,
    clippy::too_many_arguments,
    clippy::not_unsafe_ptr_arg_deref
)]

use crate::description::FmiVersion;
use crate::ffi::{self, call, get_all, none_of, set_all, slice, slice_mut, text};
use crate::instance::{Instance, Logger, Status};
use std::ffi::{c_char, c_int, c_void, CString};

type Component = *mut c_void;
type Vr = u32;
type Boolean = c_int;

/// `fmi2CallbackLogger`: printf-like; the message goes through a `%s` format.
type CallbackLogger = unsafe extern "C" fn(
    env: *mut c_void,
    instance_name: *const c_char,
    status: Status,
    category: *const c_char,
    message: *const c_char,
    ...
);

#[repr(C)]
pub struct CallbackFunctions {
    logger: Option<CallbackLogger>,
    allocate_memory: *mut c_void,
    free_memory: *mut c_void,
    step_finished: *mut c_void,
    component_environment: *mut c_void,
}

const CO_SIMULATION: c_int = 1;
const LAST_SUCCESSFUL_TIME: c_int = 2;
const TERMINATED: c_int = 3;

fn logger(env: *mut c_void, log: Option<CallbackLogger>, name: &str) -> Logger {
    let name = CString::new(name).unwrap_or_default();
    Box::new(move |status, category, message| {
        if let Some(log) = log {
            let cat = CString::new(category).unwrap_or_default();
            let msg = CString::new(message).unwrap_or_default();
            // SAFETY: the importer's callback and environment; "%s" keeps any '%' in
            // the message literal.
            unsafe {
                log(
                    env,
                    name.as_ptr(),
                    status,
                    cat.as_ptr(),
                    c"%s".as_ptr(),
                    msg.as_ptr(),
                )
            };
        }
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2SetDebugLogging(
    c: Component,
    logging_on: Boolean,
    _n_categories: usize,
    _categories: *const *const c_char,
) -> Status {
    call(c, |i| {
        i.logging_on = logging_on != 0;
        Ok(())
    })
}

#[no_mangle]
pub extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: Boolean,
    logging_on: Boolean,
) -> Component {
    ffi::guarded(|| {
        let name = text(instance_name).unwrap_or("servoscope");
        // SAFETY: the importer passes its callbacks (checked for null).
        let (log, env) = match unsafe { functions.as_ref() } {
            Some(f) => (f.logger, f.component_environment),
            None => (None, std::ptr::null_mut()),
        };
        let log = logger(env, log, name);
        let problem = if fmu_type != CO_SIMULATION {
            Some("this FMU supports co-simulation only, not model exchange")
        } else if text(resource_location).is_none() {
            Some("no resource location: the FMU's model lives in resources/")
        } else {
            None
        };
        if let Some(p) = problem {
            log(Status::Error, "logStatusError", p);
            return std::ptr::null_mut();
        }
        let resources = ffi::resources_dir(text(resource_location).unwrap_or_default());
        let token = text(guid).unwrap_or_default();
        match Instance::new(FmiVersion::V2, &resources, token, log, logging_on != 0) {
            Ok(inst) => Box::into_raw(Box::new(inst)) as Component,
            Err((log, message)) => {
                log(Status::Error, "logStatusError", &message);
                std::ptr::null_mut()
            }
        }
    })
    .unwrap_or(std::ptr::null_mut())
}

#[no_mangle]
pub extern "C" fn fmi2FreeInstance(c: Component) {
    ffi::free(c)
}

#[no_mangle]
pub extern "C" fn fmi2SetupExperiment(
    c: Component,
    tolerance_defined: Boolean,
    tolerance: f64,
    start_time: f64,
    _stop_time_defined: Boolean,
    _stop_time: f64,
) -> Status {
    call(c, |i| {
        i.setup_experiment((tolerance_defined != 0).then_some(tolerance), start_time)
    })
}

#[no_mangle]
pub extern "C" fn fmi2EnterInitializationMode(c: Component) -> Status {
    call(c, Instance::enter_initialization_as_set_up)
}

#[no_mangle]
pub extern "C" fn fmi2ExitInitializationMode(c: Component) -> Status {
    call(c, Instance::exit_initialization)
}

#[no_mangle]
pub extern "C" fn fmi2Terminate(c: Component) -> Status {
    call(c, Instance::terminate)
}

#[no_mangle]
pub extern "C" fn fmi2Reset(c: Component) -> Status {
    call(c, Instance::reset)
}

#[no_mangle]
pub extern "C" fn fmi2GetReal(c: Component, vrs: *const Vr, n: usize, values: *mut f64) -> Status {
    call(c, |i| match (slice(vrs, n), slice_mut(values, n)) {
        (Some(vrs), Some(values)) => get_all(i, vrs, values),
        _ => Err("null array".into()),
    })
}

#[no_mangle]
pub extern "C" fn fmi2SetReal(
    c: Component,
    vrs: *const Vr,
    n: usize,
    values: *const f64,
) -> Status {
    call(c, |i| match (slice(vrs, n), slice(values, n)) {
        (Some(vrs), Some(values)) => set_all(i, vrs, values),
        _ => Err("null array".into()),
    })
}

#[no_mangle]
pub extern "C" fn fmi2DoStep(
    c: Component,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior_to_current_point: Boolean,
) -> Status {
    call(c, |i| {
        i.do_step(current_communication_point, communication_step_size)
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetRealStatus(c: Component, kind: c_int, value: *mut f64) -> Status {
    call(c, |i| match (kind, value.is_null()) {
        (LAST_SUCCESSFUL_TIME, false) => {
            // SAFETY: a valid out-pointer (checked for null).
            unsafe { *value = i.get(0)? };
            Ok(())
        }
        _ => Err(format!("no real status of kind {kind}")),
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetBooleanStatus(c: Component, kind: c_int, value: *mut Boolean) -> Status {
    call(c, |_| match (kind, value.is_null()) {
        (TERMINATED, false) => {
            // SAFETY: as above.
            unsafe { *value = 0 };
            Ok(())
        }
        _ => Err(format!("no boolean status of kind {kind}")),
    })
}

/// Getters and setters of the types this FMU has no variables of.
macro_rules! no_variables_of {
    ($($get:ident, $set:ident: $ty:ty, $name:literal;)*) => {$(
        #[no_mangle]
        pub extern "C" fn $get(c: Component, _vrs: *const Vr, n: usize, _values: *mut $ty) -> Status {
            call(c, |_| none_of($name, n))
        }
        #[no_mangle]
        pub extern "C" fn $set(c: Component, _vrs: *const Vr, n: usize, _values: *const $ty) -> Status {
            call(c, |_| none_of($name, n))
        }
    )*};
}

no_variables_of! {
    fmi2GetInteger, fmi2SetInteger: c_int, "Integer";
    fmi2GetBoolean, fmi2SetBoolean: Boolean, "Boolean";
    fmi2GetString, fmi2SetString: *const c_char, "String";
}

/// Functions of features this FMU does not declare: each logs its name and fails.
macro_rules! unsupported {
    ($($name:ident($($arg:ident: $ty:ty),*);)*) => {$(
        #[no_mangle]
        pub extern "C" fn $name(c: Component $(, $arg: $ty)*) -> Status {
            $(let _ = $arg;)*
            call(c, |_| Err(format!(
                "{} is not supported: this is a co-simulation FMU without FMU state, \
                 derivatives or asynchronous steps",
                stringify!($name)
            )))
        }
    )*};
}

unsupported! {
    fmi2GetFMUstate(state: *mut *mut c_void);
    fmi2SetFMUstate(state: *mut c_void);
    fmi2FreeFMUstate(state: *mut *mut c_void);
    fmi2SerializedFMUstateSize(state: *mut c_void, size: *mut usize);
    fmi2SerializeFMUstate(state: *mut c_void, bytes: *mut c_char, size: usize);
    fmi2DeSerializeFMUstate(bytes: *const c_char, size: usize, state: *mut *mut c_void);
    fmi2GetDirectionalDerivative(unknowns: *const Vr, n_unknowns: usize, knowns: *const Vr,
        n_knowns: usize, dv_known: *const f64, dv_unknown: *mut f64);
    fmi2SetRealInputDerivatives(vrs: *const Vr, n: usize, orders: *const c_int,
        values: *const f64);
    fmi2GetRealOutputDerivatives(vrs: *const Vr, n: usize, orders: *const c_int,
        values: *mut f64);
    fmi2CancelStep();
    fmi2GetStatus(kind: c_int, value: *mut Status);
    fmi2GetIntegerStatus(kind: c_int, value: *mut c_int);
    fmi2GetStringStatus(kind: c_int, value: *mut *const c_char);
}
