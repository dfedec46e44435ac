//! The FMI 3.0 C interface (co-simulation). Declarations follow the standard's
//! `fmi3FunctionTypes.h`; the functions of other interface types and of features this
//! FMU does not declare (FMU state, derivatives, clocks) log why and return an error.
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
use std::ffi::{c_char, c_void, CString};

type Fmi3Instance = *mut c_void;
type Vr = u32;
type LogMessage = unsafe extern "C" fn(
    env: *mut c_void,
    status: Status,
    category: *const c_char,
    message: *const c_char,
);

fn logger(env: *mut c_void, log: Option<LogMessage>, name: &str) -> Logger {
    let name = name.to_string();
    Box::new(move |status, category, message| {
        if let Some(log) = log {
            let cat = CString::new(category).unwrap_or_default();
            let msg = CString::new(format!("{name}: {message}")).unwrap_or_default();
            // SAFETY: the callback and environment the importer passed at instantiation.
            unsafe { log(env, status, cat.as_ptr(), msg.as_ptr()) };
        }
    })
}

#[no_mangle]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi3SetDebugLogging(
    instance: Fmi3Instance,
    logging_on: bool,
    _n_categories: usize,
    _categories: *const *const c_char,
) -> Status {
    call(instance, |i| {
        i.logging_on = logging_on;
        Ok(())
    })
}

#[no_mangle]
pub extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: *const c_char,
    instantiation_token: *const c_char,
    resource_path: *const c_char,
    _visible: bool,
    logging_on: bool,
    event_mode_used: bool,
    _early_return_allowed: bool,
    _required_intermediate_variables: *const Vr,
    _n_required_intermediate_variables: usize,
    instance_environment: *mut c_void,
    log_message: Option<LogMessage>,
    _intermediate_update: *mut c_void,
) -> Fmi3Instance {
    ffi::guarded(|| {
        let name = text(instance_name).unwrap_or("servoscope");
        let log = logger(instance_environment, log_message, name);
        let problem = if event_mode_used {
            Some("event mode was requested, but this FMU has none (hasEventMode=\"false\")")
        } else if text(resource_path).is_none() {
            Some("no resource path: the FMU's model lives in resources/")
        } else {
            None
        };
        if let Some(p) = problem {
            log(Status::Error, "logStatusError", p);
            return std::ptr::null_mut();
        }
        let resources = ffi::resources_dir(text(resource_path).unwrap_or_default());
        let token = text(instantiation_token).unwrap_or_default();
        match Instance::new(FmiVersion::V3, &resources, token, log, logging_on) {
            Ok(inst) => Box::into_raw(Box::new(inst)) as Fmi3Instance,
            Err((log, message)) => {
                log(Status::Error, "logStatusError", &message);
                std::ptr::null_mut()
            }
        }
    })
    .unwrap_or(std::ptr::null_mut())
}

#[no_mangle]
pub extern "C" fn fmi3FreeInstance(instance: Fmi3Instance) {
    ffi::free(instance)
}

#[no_mangle]
pub extern "C" fn fmi3EnterInitializationMode(
    instance: Fmi3Instance,
    tolerance_defined: bool,
    tolerance: f64,
    start_time: f64,
    _stop_time_defined: bool,
    _stop_time: f64,
) -> Status {
    call(instance, |i| {
        i.enter_initialization(tolerance_defined.then_some(tolerance), start_time)
    })
}

#[no_mangle]
pub extern "C" fn fmi3ExitInitializationMode(instance: Fmi3Instance) -> Status {
    call(instance, Instance::exit_initialization)
}

#[no_mangle]
pub extern "C" fn fmi3Terminate(instance: Fmi3Instance) -> Status {
    call(instance, Instance::terminate)
}

#[no_mangle]
pub extern "C" fn fmi3Reset(instance: Fmi3Instance) -> Status {
    call(instance, Instance::reset)
}

#[no_mangle]
pub extern "C" fn fmi3GetFloat64(
    instance: Fmi3Instance,
    vrs: *const Vr,
    n_vrs: usize,
    values: *mut f64,
    n_values: usize,
) -> Status {
    call(instance, |i| {
        match (slice(vrs, n_vrs), slice_mut(values, n_values)) {
            (Some(vrs), Some(values)) => get_all(i, vrs, values),
            _ => Err("null array".into()),
        }
    })
}

#[no_mangle]
pub extern "C" fn fmi3SetFloat64(
    instance: Fmi3Instance,
    vrs: *const Vr,
    n_vrs: usize,
    values: *const f64,
    n_values: usize,
) -> Status {
    call(instance, |i| {
        match (slice(vrs, n_vrs), slice(values, n_values)) {
            (Some(vrs), Some(values)) => set_all(i, vrs, values),
            _ => Err("null array".into()),
        }
    })
}

#[no_mangle]
pub extern "C" fn fmi3DoStep(
    instance: Fmi3Instance,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior_to_current_point: bool,
    event_handling_needed: *mut bool,
    terminate_simulation: *mut bool,
    early_return: *mut bool,
    last_successful_time: *mut f64,
) -> Status {
    let status = call(instance, |i| {
        i.do_step(current_communication_point, communication_step_size)
    });
    // SAFETY: the importer passes valid out-pointers (checked for null).
    unsafe {
        for flag in [event_handling_needed, terminate_simulation, early_return] {
            if !flag.is_null() {
                *flag = false;
            }
        }
        if !last_successful_time.is_null() {
            *last_successful_time = current_communication_point
                + if status == Status::Ok {
                    communication_step_size
                } else {
                    0.0
                };
        }
    }
    status
}

/// Getters and setters of the types this FMU has no variables of.
macro_rules! no_variables_of {
    ($($get:ident, $set:ident: $ty:ty, $name:literal;)*) => {$(
        #[no_mangle]
        pub extern "C" fn $get(
            instance: Fmi3Instance,
            _vrs: *const Vr,
            n_vrs: usize,
            _values: *mut $ty,
            _n_values: usize,
        ) -> Status {
            call(instance, |_| none_of($name, n_vrs))
        }
        #[no_mangle]
        pub extern "C" fn $set(
            instance: Fmi3Instance,
            _vrs: *const Vr,
            n_vrs: usize,
            _values: *const $ty,
            _n_values: usize,
        ) -> Status {
            call(instance, |_| none_of($name, n_vrs))
        }
    )*};
}

no_variables_of! {
    fmi3GetFloat32, fmi3SetFloat32: f32, "Float32";
    fmi3GetInt8, fmi3SetInt8: i8, "Int8";
    fmi3GetUInt8, fmi3SetUInt8: u8, "UInt8";
    fmi3GetInt16, fmi3SetInt16: i16, "Int16";
    fmi3GetUInt16, fmi3SetUInt16: u16, "UInt16";
    fmi3GetInt32, fmi3SetInt32: i32, "Int32";
    fmi3GetUInt32, fmi3SetUInt32: u32, "UInt32";
    fmi3GetInt64, fmi3SetInt64: i64, "Int64";
    fmi3GetUInt64, fmi3SetUInt64: u64, "UInt64";
    fmi3GetBoolean, fmi3SetBoolean: bool, "Boolean";
    fmi3GetString, fmi3SetString: *const c_char, "String";
}

#[no_mangle]
pub extern "C" fn fmi3GetBinary(
    instance: Fmi3Instance,
    _vrs: *const Vr,
    n_vrs: usize,
    _sizes: *mut usize,
    _values: *mut *const u8,
    _n_values: usize,
) -> Status {
    call(instance, |_| none_of("Binary", n_vrs))
}

#[no_mangle]
pub extern "C" fn fmi3SetBinary(
    instance: Fmi3Instance,
    _vrs: *const Vr,
    n_vrs: usize,
    _sizes: *const usize,
    _values: *const *const u8,
    _n_values: usize,
) -> Status {
    call(instance, |_| none_of("Binary", n_vrs))
}

#[no_mangle]
pub extern "C" fn fmi3GetClock(
    instance: Fmi3Instance,
    _vrs: *const Vr,
    n_vrs: usize,
    _values: *mut bool,
) -> Status {
    call(instance, |_| none_of("Clock", n_vrs))
}

#[no_mangle]
pub extern "C" fn fmi3SetClock(
    instance: Fmi3Instance,
    _vrs: *const Vr,
    n_vrs: usize,
    _values: *const bool,
) -> Status {
    call(instance, |_| none_of("Clock", n_vrs))
}

/// Functions of features this FMU does not declare: each logs its name and fails.
macro_rules! unsupported {
    ($($name:ident($($arg:ident: $ty:ty),*);)*) => {$(
        #[no_mangle]
        pub extern "C" fn $name(instance: Fmi3Instance $(, $arg: $ty)*) -> Status {
            $(let _ = $arg;)*
            call(instance, |_| Err(format!(
                "{} is not supported: this is a co-simulation FMU without FMU state, \
                 derivatives, clocks or event mode",
                stringify!($name)
            )))
        }
    )*};
}

unsupported! {
    fmi3EnterEventMode();
    fmi3GetNumberOfVariableDependencies(vr: Vr, n: *mut usize);
    fmi3GetVariableDependencies(dependent: Vr, element_indices_of_dependent: *mut usize,
        independents: *mut Vr, element_indices_of_independents: *mut usize,
        dependency_kinds: *mut i32, n: usize);
    fmi3GetFMUState(state: *mut *mut c_void);
    fmi3SetFMUState(state: *mut c_void);
    fmi3FreeFMUState(state: *mut *mut c_void);
    fmi3SerializedFMUStateSize(state: *mut c_void, size: *mut usize);
    fmi3SerializeFMUState(state: *mut c_void, bytes: *mut u8, size: usize);
    fmi3DeserializeFMUState(bytes: *const u8, size: usize, state: *mut *mut c_void);
    fmi3GetDirectionalDerivative(unknowns: *const Vr, n_unknowns: usize, knowns: *const Vr,
        n_knowns: usize, seed: *const f64, n_seed: usize, sensitivity: *mut f64,
        n_sensitivity: usize);
    fmi3GetAdjointDerivative(unknowns: *const Vr, n_unknowns: usize, knowns: *const Vr,
        n_knowns: usize, seed: *const f64, n_seed: usize, sensitivity: *mut f64,
        n_sensitivity: usize);
    fmi3EnterConfigurationMode();
    fmi3ExitConfigurationMode();
    fmi3GetIntervalDecimal(vrs: *const Vr, n: usize, intervals: *mut f64, qualifiers: *mut i32);
    fmi3GetIntervalFraction(vrs: *const Vr, n: usize, counters: *mut u64,
        resolutions: *mut u64, qualifiers: *mut i32);
    fmi3GetShiftDecimal(vrs: *const Vr, n: usize, shifts: *mut f64);
    fmi3GetShiftFraction(vrs: *const Vr, n: usize, counters: *mut u64, resolutions: *mut u64);
    fmi3SetIntervalDecimal(vrs: *const Vr, n: usize, intervals: *const f64);
    fmi3SetIntervalFraction(vrs: *const Vr, n: usize, counters: *const u64,
        resolutions: *const u64);
    fmi3SetShiftDecimal(vrs: *const Vr, n: usize, shifts: *const f64);
    fmi3SetShiftFraction(vrs: *const Vr, n: usize, counters: *const u64,
        resolutions: *const u64);
    fmi3EvaluateDiscreteStates();
    fmi3UpdateDiscreteStates(discrete_states_need_update: *mut bool,
        terminate_simulation: *mut bool, nominals_changed: *mut bool,
        values_changed: *mut bool, next_event_time_defined: *mut bool,
        next_event_time: *mut f64);
    fmi3EnterContinuousTimeMode();
    fmi3CompletedIntegratorStep(no_set_fmu_state_prior: bool, enter_event_mode: *mut bool,
        terminate_simulation: *mut bool);
    fmi3SetTime(time: f64);
    fmi3SetContinuousStates(x: *const f64, n: usize);
    fmi3GetContinuousStateDerivatives(dx: *mut f64, n: usize);
    fmi3GetEventIndicators(g: *mut f64, n: usize);
    fmi3GetContinuousStates(x: *mut f64, n: usize);
    fmi3GetNominalsOfContinuousStates(nominals: *mut f64, n: usize);
    fmi3GetNumberOfEventIndicators(n: *mut usize);
    fmi3GetNumberOfContinuousStates(n: *mut usize);
    fmi3EnterStepMode();
    fmi3GetOutputDerivatives(vrs: *const Vr, n_vrs: usize, orders: *const i32,
        values: *mut f64, n_values: usize);
    fmi3ActivateModelPartition(clock: Vr, activation_time: f64);
}

/// Instantiation for the interface types this FMU does not provide.
#[no_mangle]
pub extern "C" fn fmi3InstantiateModelExchange(
    _instance_name: *const c_char,
    _instantiation_token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    _logging_on: bool,
    instance_environment: *mut c_void,
    log_message: Option<LogMessage>,
) -> Fmi3Instance {
    refuse_interface(instance_environment, log_message, "model exchange")
}

#[no_mangle]
pub extern "C" fn fmi3InstantiateScheduledExecution(
    _instance_name: *const c_char,
    _instantiation_token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    _logging_on: bool,
    instance_environment: *mut c_void,
    log_message: Option<LogMessage>,
    _clock_update: *mut c_void,
    _lock_preemption: *mut c_void,
    _unlock_preemption: *mut c_void,
) -> Fmi3Instance {
    refuse_interface(instance_environment, log_message, "scheduled execution")
}

fn refuse_interface(env: *mut c_void, log: Option<LogMessage>, what: &str) -> Fmi3Instance {
    let _ = ffi::guarded(|| {
        logger(env, log, "servoscope")(
            Status::Error,
            "logStatusError",
            &format!("this FMU supports co-simulation only, not {what}"),
        )
    });
    std::ptr::null_mut()
}
