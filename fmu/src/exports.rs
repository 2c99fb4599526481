//! The FMI 3.0 C functions, each as `fmi3FunctionTypes.h` declares it. Co-simulation and the
//! common functions work; Float64 and Boolean are the types this FMU's variables have; every
//! other function of the standard is exported too, so an importer that binds them all at load
//! can, and refuses with a logged error.
#![allow(non_snake_case, clippy::missing_safety_doc)]

use std::ffi::{c_char, c_void};
use std::slice;

use crate::handle::{ERROR, Handle, Instantiate, LogMessage, Logger, OK, Status, resources_folder, text};

/// `fmi3Instance`.
type Instance = *mut c_void;
/// `fmi3ValueReference`.
type Reference = u32;

/// The handle behind an instance pointer.
///
/// # Safety
/// `instance` is null or a pointer `fmi3InstantiateCoSimulation` returned and
/// `fmi3FreeInstance` has not freed.
unsafe fn handle<'a>(instance: Instance) -> Option<&'a mut Handle> {
    // SAFETY: the caller's promise; the importer calls one instance from one thread at a time.
    unsafe { instance.cast::<Handle>().as_mut() }
}

/// A slice from an importer's pointer and count (empty when the count is 0).
///
/// # Safety
/// `data` points to `count` values, or `count` is 0.
unsafe fn borrowed<'a, T>(data: *const T, count: usize) -> &'a [T] {
    if count == 0 || data.is_null() { &[] } else { unsafe { slice::from_raw_parts(data, count) } }
}

/// A mutable slice from an importer's pointer and count.
///
/// # Safety
/// `data` points to `count` writable values, or `count` is 0.
unsafe fn borrowed_mut<'a, T>(data: *mut T, count: usize) -> &'a mut [T] {
    if count == 0 || data.is_null() { &mut [] } else { unsafe { slice::from_raw_parts_mut(data, count) } }
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: Instance,
    _on: bool,
    _n: usize,
    _categories: *const *const c_char,
) -> Status {
    // SAFETY: the importer passes an instance it made.
    if unsafe { handle(instance) }.is_some() { OK } else { ERROR }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    name: *const c_char,
    token: *const c_char,
    resource_path: *const c_char,
    _visible: bool,
    _logging_on: bool,
    event_mode_used: bool,
    early_return_allowed: bool,
    _required_intermediate: *const Reference,
    _n_required_intermediate: usize,
    environment: *mut c_void,
    log: Option<LogMessage>,
    _intermediate_update: *mut c_void,
) -> Instance {
    let logger = Logger::new(environment, log);
    // SAFETY: the importer passes NUL-terminated strings or null.
    let (name, token, path) = unsafe { (text(name).unwrap_or("?"), text(token), text(resource_path)) };
    let refuse = |why: &str| {
        logger.error(ERROR, name, why);
        std::ptr::null_mut()
    };
    if event_mode_used || early_return_allowed {
        return refuse("event mode and early return are not supported (hint: instantiate with both false)");
    }
    let (Some(token), Some(path)) = (token, path) else {
        return refuse("no instantiation token or resource path (hint: both are required)");
    };
    let folder = resources_folder(path);
    let args = Instantiate { name, token, resources: &folder };
    match std::panic::catch_unwind(|| Handle::instantiate(&args, logger)) {
        Ok(Some(handle)) => Box::into_raw(handle).cast(),
        Ok(None) => std::ptr::null_mut(),
        Err(_) => refuse("panicked while instantiating (a bug in hilbridge: please report it)"),
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeInstance(instance: Instance) {
    if !instance.is_null() {
        // SAFETY: made by Box::into_raw in fmi3InstantiateCoSimulation, freed once.
        drop(unsafe { Box::from_raw(instance.cast::<Handle>()) });
    }
}

/// Runs `call` on the instance's handle, `fmi3Error` for a null instance.
///
/// # Safety
/// As [`handle`].
unsafe fn with(instance: Instance, call: impl FnOnce(&mut Handle) -> Status) -> Status {
    // SAFETY: the caller's promise.
    unsafe { handle(instance) }.map_or(ERROR, call)
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    instance: Instance,
    _tolerance_defined: bool,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: bool,
    _stop_time: f64,
) -> Status {
    unsafe { with(instance, |h| h.call(|i| i.enter_initialization(start_time))) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3ExitInitializationMode(instance: Instance) -> Status {
    unsafe { with(instance, |h| h.call(|i| i.exit_initialization())) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Terminate(instance: Instance) -> Status {
    unsafe { with(instance, |h| h.call(|i| i.terminate())) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Reset(instance: Instance) -> Status {
    unsafe { with(instance, |h| h.call(|i| i.reset())) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetFloat64(
    instance: Instance,
    vrs: *const Reference,
    n: usize,
    values: *mut f64,
    n_values: usize,
) -> Status {
    // SAFETY: the importer's arrays are as long as it says.
    unsafe { with(instance, |h| h.call(|i| i.get_float64(borrowed(vrs, n), borrowed_mut(values, n_values)))) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetFloat64(
    instance: Instance,
    vrs: *const Reference,
    n: usize,
    values: *const f64,
    n_values: usize,
) -> Status {
    // SAFETY: the importer's arrays are as long as it says.
    unsafe { with(instance, |h| h.call(|i| i.set_float64(borrowed(vrs, n), borrowed(values, n_values)))) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetBoolean(
    instance: Instance,
    vrs: *const Reference,
    n: usize,
    values: *mut bool,
    n_values: usize,
) -> Status {
    // SAFETY: the importer's arrays are as long as it says.
    unsafe { with(instance, |h| h.call(|i| i.get_boolean(borrowed(vrs, n), borrowed_mut(values, n_values)))) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetBoolean(
    instance: Instance,
    vrs: *const Reference,
    n: usize,
    values: *const bool,
    n_values: usize,
) -> Status {
    // SAFETY: the importer's arrays are as long as it says (C's _Bool is Rust's bool).
    unsafe { with(instance, |h| h.call(|i| i.set_boolean(borrowed(vrs, n), borrowed(values, n_values)))) }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterStepMode(instance: Instance) -> Status {
    // SAFETY: the importer passes an instance it made.
    unsafe {
        with(instance, |h| {
            if h.phase_is_step() { OK } else { h.unsupported("fmi3EnterStepMode outside step mode") }
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3DoStep(
    instance: Instance,
    current: f64,
    size: f64,
    _no_set_state_prior: bool,
    event_handling_needed: *mut bool,
    terminate_simulation: *mut bool,
    early_return: *mut bool,
    last_successful_time: *mut f64,
) -> Status {
    // SAFETY: the importer passes an instance it made and writable flags (or null).
    unsafe {
        with(instance, |h| {
            let status = h.call(|i| i.do_step(current, size));
            for flag in [event_handling_needed, terminate_simulation, early_return] {
                if let Some(flag) = flag.as_mut() {
                    *flag = false;
                }
            }
            if let Some(time) = last_successful_time.as_mut() {
                *time = if status == OK { current + size } else { current };
            }
            status
        })
    }
}

/// Exports each named function with its C parameters, refusing with a logged error.
macro_rules! unsupported {
    ($($name:ident($($arg:ident: $ty:ty),*);)*) => {$(
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(instance: Instance, $($arg: $ty),*) -> Status {
            let _ = ($($arg),*);
            // SAFETY: the importer passes an instance it made.
            unsafe { with(instance, |h| h.unsupported(stringify!($name))) }
        }
    )*};
}

type Out = *mut c_void;
type In = *const c_void;

unsupported! {
    fmi3EnterEventMode();
    fmi3GetFloat32(a: *const Reference, b: usize, c: Out, d: usize);
    fmi3GetInt8(a: *const Reference, b: usize, c: Out, d: usize);
    fmi3GetUInt8(a: *const Reference, b: usize, c: Out, d: usize);
    fmi3GetInt16(a: *const Reference, b: usize, c: Out, d: usize);
    fmi3GetUInt16(a: *const Reference, b: usize, c: Out, d: usize);
    fmi3GetInt32(a: *const Reference, b: usize, c: Out, d: usize);
    fmi3GetUInt32(a: *const Reference, b: usize, c: Out, d: usize);
    fmi3GetInt64(a: *const Reference, b: usize, c: Out, d: usize);
    fmi3GetUInt64(a: *const Reference, b: usize, c: Out, d: usize);
    fmi3GetString(a: *const Reference, b: usize, c: Out, d: usize);
    fmi3GetBinary(a: *const Reference, b: usize, c: *mut usize, d: Out, e: usize);
    fmi3GetClock(a: *const Reference, b: usize, c: Out);
    fmi3SetFloat32(a: *const Reference, b: usize, c: In, d: usize);
    fmi3SetInt8(a: *const Reference, b: usize, c: In, d: usize);
    fmi3SetUInt8(a: *const Reference, b: usize, c: In, d: usize);
    fmi3SetInt16(a: *const Reference, b: usize, c: In, d: usize);
    fmi3SetUInt16(a: *const Reference, b: usize, c: In, d: usize);
    fmi3SetInt32(a: *const Reference, b: usize, c: In, d: usize);
    fmi3SetUInt32(a: *const Reference, b: usize, c: In, d: usize);
    fmi3SetInt64(a: *const Reference, b: usize, c: In, d: usize);
    fmi3SetUInt64(a: *const Reference, b: usize, c: In, d: usize);
    fmi3SetString(a: *const Reference, b: usize, c: In, d: usize);
    fmi3SetBinary(a: *const Reference, b: usize, c: *const usize, d: In, e: usize);
    fmi3SetClock(a: *const Reference, b: usize, c: In);
    fmi3GetNumberOfVariableDependencies(a: Reference, b: *mut usize);
    fmi3GetVariableDependencies(a: Reference, b: *mut usize, c: *mut Reference, d: *mut usize, e: Out, f: usize);
    fmi3GetFMUState(a: *mut *mut c_void);
    fmi3SetFMUState(a: *mut c_void);
    fmi3FreeFMUState(a: *mut *mut c_void);
    fmi3SerializedFMUStateSize(a: *mut c_void, b: *mut usize);
    fmi3SerializeFMUState(a: *mut c_void, b: *mut u8, c: usize);
    fmi3DeserializeFMUState(a: *const u8, b: usize, c: *mut *mut c_void);
    fmi3GetDirectionalDerivative(a: *const Reference, b: usize, c: *const Reference, d: usize, e: *const f64, f: usize, g: *mut f64, h: usize);
    fmi3GetAdjointDerivative(a: *const Reference, b: usize, c: *const Reference, d: usize, e: *const f64, f: usize, g: *mut f64, h: usize);
    fmi3EnterConfigurationMode();
    fmi3ExitConfigurationMode();
    fmi3GetIntervalDecimal(a: *const Reference, b: usize, c: *mut f64, d: Out);
    fmi3GetIntervalFraction(a: *const Reference, b: usize, c: *mut u64, d: *mut u64, e: Out);
    fmi3GetShiftDecimal(a: *const Reference, b: usize, c: *mut f64);
    fmi3GetShiftFraction(a: *const Reference, b: usize, c: *mut u64, d: *mut u64);
    fmi3SetIntervalDecimal(a: *const Reference, b: usize, c: *const f64);
    fmi3SetIntervalFraction(a: *const Reference, b: usize, c: *const u64, d: *const u64);
    fmi3SetShiftDecimal(a: *const Reference, b: usize, c: *const f64);
    fmi3SetShiftFraction(a: *const Reference, b: usize, c: *const u64, d: *const u64);
    fmi3EvaluateDiscreteStates();
    fmi3UpdateDiscreteStates(a: *mut bool, b: *mut bool, c: *mut bool, d: *mut bool, e: *mut bool, f: *mut f64);
    fmi3EnterContinuousTimeMode();
    fmi3CompletedIntegratorStep(a: bool, b: *mut bool, c: *mut bool);
    fmi3SetTime(a: f64);
    fmi3SetContinuousStates(a: *const f64, b: usize);
    fmi3GetContinuousStateDerivatives(a: *mut f64, b: usize);
    fmi3GetEventIndicators(a: *mut f64, b: usize);
    fmi3GetContinuousStates(a: *mut f64, b: usize);
    fmi3GetNominalsOfContinuousStates(a: *mut f64, b: usize);
    fmi3GetNumberOfEventIndicators(a: *mut usize);
    fmi3GetNumberOfContinuousStates(a: *mut usize);
    fmi3GetOutputDerivatives(a: *const Reference, b: usize, c: *const i32, d: *mut f64, e: usize);
    fmi3ActivateModelPartition(a: Reference, b: f64);
}

/// This FMU is co-simulation only: the other interfaces' instantiation refuses (there is no
/// instance to log through, so it returns null silently, as the standard allows).
#[unsafe(no_mangle)]
pub extern "C" fn fmi3InstantiateModelExchange(
    _name: *const c_char,
    _token: *const c_char,
    _resources: *const c_char,
    _visible: bool,
    _logging_on: bool,
    _environment: *mut c_void,
    _log: Option<LogMessage>,
) -> Instance {
    std::ptr::null_mut()
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi3InstantiateScheduledExecution(
    _name: *const c_char,
    _token: *const c_char,
    _resources: *const c_char,
    _visible: bool,
    _logging_on: bool,
    _environment: *mut c_void,
    _log: Option<LogMessage>,
    _clock_update: *mut c_void,
    _lock_preemption: *mut c_void,
    _unlock_preemption: *mut c_void,
) -> Instance {
    std::ptr::null_mut()
}
