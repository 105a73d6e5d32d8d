//! The FMI 2.0 C ABI: the 34 `fmi2*` functions of a co-simulation FMU, and nothing else.
//!
//! This is the only module of the workspace with hand-written `unsafe` code (flatc's generated FlatBuffers
//! module and the vendored zenoh-sync carry their own). Its contract with the importer is the FMI 2.0
//! standard's: an `fmi2Component` passed in is NULL or a pointer returned by `fmi2Instantiate` and not yet given to
//! `fmi2FreeInstance`; calls on one instance are not concurrent (FMI 2.0 §2.1: "FMI functions of one instance do
//! not need to be thread safe"); array arguments point to at least `n` elements; strings are NUL-terminated and
//! live for the duration of the call; an `fmi2FMUstate` passed in is NULL or was made by this FMU's
//! `fmi2GetFMUstate`/`fmi2DeSerializeFMUstate` and not yet freed.
//!
//! Every function checks NULL pointers before dereferencing them, runs its body inside `catch_unwind` (a panic
//! becomes `fmi2Error` and a log message, never an abort of the host), and forwards the messages the safe
//! [`Instance`] queued to the importer's logger. All behaviour lives in [`crate::instance`].
#![allow(unsafe_code)]
#![warn(clippy::undocumented_unsafe_blocks, clippy::missing_safety_doc)]

use std::{
    ffi::{CStr, CString, c_char, c_int, c_uint, c_void},
    panic::{AssertUnwindSafe, catch_unwind},
};

use crate::instance::{Instance, Status};

/// `fmi2Component`.
pub type Component = *mut c_void;
/// `fmi2ComponentEnvironment`.
pub type ComponentEnvironment = *mut c_void;
/// `fmi2FMUstate`.
pub type FmuState = *mut c_void;
/// `fmi2ValueReference`.
pub type ValueReference = c_uint;
/// `fmi2Boolean`.
pub type Boolean = c_int;
/// `fmi2String`.
pub type FmiString = *const c_char;
/// `fmi2Status`.
pub type FmiStatus = c_int;

/// `fmi2CallbackLogger`: printf-style and variadic.
pub type Logger = unsafe extern "C" fn(ComponentEnvironment, FmiString, FmiStatus, FmiString, FmiString, ...);

/// `fmi2CallbackFunctions`.
#[repr(C)]
#[derive(Debug)]
pub struct CallbackFunctions {
    pub logger: Option<Logger>,
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub step_finished: Option<unsafe extern "C" fn(ComponentEnvironment, FmiStatus)>,
    pub component_environment: ComponentEnvironment,
}

/// What an `fmi2Component` points to.
struct Wrapper {
    inst: Instance,
    logger: Option<Logger>,
    env: ComponentEnvironment,
    name: CString,
}

/// Marks the boxes of `fmi2FMUstate` ("TGLVSTAT").
const STATE_TAG: u64 = 0x5447_4c56_5354_4154;

/// What an `fmi2FMUstate` points to: the serialised state bytes.
struct StateBox {
    tag: u64,
    bytes: Vec<u8>,
}

/// Calls the importer's logger with `"%s"` as the format, so that no message text is read as a format.
fn log_to(logger: Option<Logger>, env: ComponentEnvironment, name: &CStr, status: Status, category: &str, msg: &str) {
    let Some(logger) = logger else { return };
    // '#' escapes value-reference placeholders in FMI 2.0 messages, so a literal '#' is written "##".
    let msg = CString::new(msg.replace('#', "##").replace('\0', "")).unwrap_or_default();
    let category = CString::new(category).unwrap_or_default();
    // SAFETY: `logger` is the importer's callback, valid until fmi2FreeInstance (FMI 2.0 §2.1.5). Every string
    // argument is NUL-terminated and outlives the call, and the format "%s" consumes exactly the one `char *`
    // variadic argument passed.
    unsafe { logger(env, name.as_ptr(), status as FmiStatus, category.as_ptr(), c"%s".as_ptr(), msg.as_ptr()) }
}

fn emit(w: &mut Wrapper) {
    for rec in w.inst.drain_log() {
        log_to(w.logger, w.env, &w.name, rec.status, rec.category, &rec.message);
    }
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Runs `f` on the instance behind `c`, catching panics, and forwards the log.
///
/// # Safety
/// `c` is NULL or a live component of this FMU that no other thread uses during the call.
unsafe fn with_instance(c: Component, func: &str, f: impl FnOnce(&mut Instance) -> Status) -> FmiStatus {
    if c.is_null() {
        return Status::Error as FmiStatus;
    }
    // SAFETY: by this function's contract `c` came from `Box::into_raw` in fmi2Instantiate, is not freed, and is
    // not used concurrently, so a unique reference is sound.
    let w = unsafe { &mut *(c as *mut Wrapper) };
    if w.inst.logging("logAll") {
        w.inst.log(Status::Ok, "logAll", format!("{func} in state {:?}", w.inst.mode()));
    }
    let status = match catch_unwind(AssertUnwindSafe(|| f(&mut w.inst))) {
        Ok(s) => s,
        Err(p) => w.inst.error(format!("{func}: internal error: {}", panic_message(&*p))),
    };
    // Logging must not unwind either.
    if catch_unwind(AssertUnwindSafe(|| emit(w))).is_err() {
        return Status::Error as FmiStatus;
    }
    status as FmiStatus
}

/// A slice from a C array, with the FMI rule that `n == 0` accepts NULL. `None` means NULL with `n > 0`.
///
/// # Safety
/// A non-NULL `p` points to `n` initialised, aligned `T`s that live for `'a` and are not written meanwhile.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: non-NULL and `n > 0`; the rest is this function's contract.
        Some(unsafe { std::slice::from_raw_parts(p, n) })
    }
}

/// A mutable slice from a C array (see [`slice`]).
///
/// # Safety
/// A non-NULL `p` points to `n` aligned `T`s, writable and not otherwise accessed for `'a`.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: non-NULL and `n > 0`; the rest is this function's contract.
        Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
    }
}

/// A string argument; `None` for NULL or invalid UTF-8.
///
/// # Safety
/// A non-NULL `p` points to a NUL-terminated string that lives for `'a`.
unsafe fn string<'a>(p: FmiString) -> Option<&'a str> {
    if p.is_null() {
        return None;
    }
    // SAFETY: non-NULL; NUL-terminated by this function's contract.
    unsafe { CStr::from_ptr(p) }.to_str().ok()
}

fn null_argument(inst: &mut Instance, func: &str, arg: &str) -> Status {
    inst.error(format!("{func}: argument {arg} must not be NULL"))
}

// ---------------------------------------------------------------------------------------------------------------
// Inquire platform and version.

/// `fmi2GetTypesPlatform`: `"default"`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> FmiString {
    c"default".as_ptr()
}

/// `fmi2GetVersion`: `"2.0"`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetVersion() -> FmiString {
    c"2.0".as_ptr()
}

// ---------------------------------------------------------------------------------------------------------------
// Creation and destruction.

/// `fmi2Instantiate`.
///
/// # Safety
/// String arguments are NULL or NUL-terminated; `functions` is NULL or points to a valid `fmi2CallbackFunctions`
/// whose logger, if any, stays valid until `fmi2FreeInstance`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: FmiString,
    fmu_type: c_int,
    fmu_guid: FmiString,
    fmu_resource_location: FmiString,
    functions: *const CallbackFunctions,
    _visible: Boolean,
    logging_on: Boolean,
) -> Component {
    let made = catch_unwind(AssertUnwindSafe(|| {
        let (logger, env) = if functions.is_null() {
            (None, std::ptr::null_mut())
        } else {
            // SAFETY: non-NULL and valid for the call by this function's contract; the two fields are copied.
            let f = unsafe { &*functions };
            (f.logger, f.component_environment)
        };
        // SAFETY: NULL or NUL-terminated for the call, by this function's contract.
        let name = unsafe { string(instance_name) };
        // SAFETY: as above.
        let guid = unsafe { string(fmu_guid) };
        // SAFETY: as above.
        let resources = unsafe { string(fmu_resource_location) };
        let log_name = CString::new(name.unwrap_or("teleglove")).unwrap_or_default();
        let fail = |msg: String| {
            log_to(logger, env, &log_name, Status::Error, "logStatusError", &format!("fmi2Instantiate: {msg}"));
            std::ptr::null_mut()
        };
        let Some(name) = name else { return fail("instanceName must not be NULL".into()) };
        let Some(guid) = guid else { return fail("fmuGUID must not be NULL".into()) };
        match Instance::new(name, fmu_type, guid, resources, logging_on != 0) {
            Ok(inst) => {
                let mut w = Box::new(Wrapper { inst, logger, env, name: log_name.clone() });
                emit(&mut w);
                Box::into_raw(w) as Component
            }
            Err(e) => fail(e.to_string()),
        }
    }));
    made.unwrap_or(std::ptr::null_mut())
}

/// `fmi2FreeInstance`: NULL is a no-op.
///
/// # Safety
/// `c` is NULL or a live component of this FMU, not used afterwards.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: Component) {
    if c.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: `c` came from `Box::into_raw` in fmi2Instantiate and the importer gives up its use now.
        drop(unsafe { Box::from_raw(c as *mut Wrapper) });
    }));
}

/// `fmi2SetDebugLogging`.
///
/// # Safety
/// `c` as for every function; `categories` is NULL or points to `n` string pointers.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Component,
    logging_on: Boolean,
    n: usize,
    categories: *const FmiString,
) -> FmiStatus {
    let body = |inst: &mut Instance| {
        // SAFETY: `categories` points to `n` pointers by this function's contract.
        let Some(ptrs) = (unsafe { slice(categories, n) }) else {
            return null_argument(inst, "fmi2SetDebugLogging", "categories");
        };
        let mut names = Vec::with_capacity(n);
        for &p in ptrs {
            // SAFETY: each entry is NULL or NUL-terminated.
            match unsafe { string(p) } {
                Some(s) => names.push(s),
                None => return inst.error("fmi2SetDebugLogging: a category is NULL or not UTF-8"),
            }
        }
        inst.set_debug_logging(logging_on != 0, &names)
    };
    // SAFETY: the importer's contract for `c` (module documentation).
    unsafe { with_instance(c, "fmi2SetDebugLogging", body) }
}

// ---------------------------------------------------------------------------------------------------------------
// Initialization, termination, reset.

/// `fmi2SetupExperiment`.
///
/// # Safety
/// `c` as for every function (module documentation).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Component,
    _tolerance_defined: Boolean,
    _tolerance: f64,
    start_time: f64,
    stop_time_defined: Boolean,
    stop_time: f64,
) -> FmiStatus {
    let stop = (stop_time_defined != 0).then_some(stop_time);
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2SetupExperiment", |inst| inst.setup_experiment(start_time, stop)) }
}

/// `fmi2EnterInitializationMode`.
///
/// # Safety
/// `c` as for every function (module documentation).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Component) -> FmiStatus {
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2EnterInitializationMode", Instance::enter_initialization_mode) }
}

/// `fmi2ExitInitializationMode`.
///
/// # Safety
/// `c` as for every function (module documentation).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Component) -> FmiStatus {
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2ExitInitializationMode", Instance::exit_initialization_mode) }
}

/// `fmi2Terminate`.
///
/// # Safety
/// `c` as for every function (module documentation).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: Component) -> FmiStatus {
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2Terminate", Instance::terminate) }
}

/// `fmi2Reset`.
///
/// # Safety
/// `c` as for every function (module documentation).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: Component) -> FmiStatus {
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2Reset", Instance::reset) }
}

// ---------------------------------------------------------------------------------------------------------------
// Getting and setting variable values.

macro_rules! getter {
    ($(#[$doc:meta])* $name:ident, $c_ty:ty, $method:ident, $rust_ty:ty, $to_c:expr) => {
        $(#[$doc])*
        ///
        /// # Safety
        /// `c` as for every function; `vr` and `value` are NULL or point to `nvr` elements.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(c: Component, vr: *const ValueReference, nvr: usize, value: *mut $c_ty) -> FmiStatus {
            let func = stringify!($name);
            let body = |inst: &mut Instance| {
                // SAFETY: `vr` points to `nvr` value references by this function's contract.
                let Some(vrs) = (unsafe { slice(vr, nvr) }) else { return null_argument(inst, func, "vr") };
                // SAFETY: `value` points to `nvr` writable elements by this function's contract.
                let Some(out) = (unsafe { slice_mut(value, nvr) }) else {
                    return null_argument(inst, func, "value");
                };
                let mut tmp: Vec<$rust_ty> = vec![Default::default(); nvr];
                let status = inst.$method(vrs, &mut tmp);
                if status <= Status::Warning {
                    for (o, x) in out.iter_mut().zip(tmp) {
                        *o = $to_c(x);
                    }
                }
                status
            };
            // SAFETY: the importer's contract for `c`.
            unsafe { with_instance(c, func, body) }
        }
    };
}

getter!(
    /// `fmi2GetReal`.
    fmi2GetReal, f64, get_real, f64, |x| x
);
getter!(
    /// `fmi2GetInteger`.
    fmi2GetInteger, c_int, get_integer, i32, |x| x
);
getter!(
    /// `fmi2GetBoolean`.
    fmi2GetBoolean, Boolean, get_boolean, bool, |x: bool| x as Boolean
);

/// `fmi2GetString`: the returned strings stay valid until the next call on this instance.
///
/// # Safety
/// `c` as for every function; `vr` and `value` are NULL or point to `nvr` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetString(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    value: *mut FmiString,
) -> FmiStatus {
    let body = |inst: &mut Instance| {
        // SAFETY: `vr` points to `nvr` value references by this function's contract.
        let Some(vrs) = (unsafe { slice(vr, nvr) }) else { return null_argument(inst, "fmi2GetString", "vr") };
        // SAFETY: `value` points to `nvr` writable pointers by this function's contract.
        let Some(out) = (unsafe { slice_mut(value, nvr) }) else {
            return null_argument(inst, "fmi2GetString", "value");
        };
        inst.get_string(vrs, out)
    };
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2GetString", body) }
}

macro_rules! setter {
    ($(#[$doc:meta])* $name:ident, $c_ty:ty, $method:ident, $to_rust:expr) => {
        $(#[$doc])*
        ///
        /// # Safety
        /// `c` as for every function; `vr` and `value` are NULL or point to `nvr` elements.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(c: Component, vr: *const ValueReference, nvr: usize, value: *const $c_ty) -> FmiStatus {
            let func = stringify!($name);
            let body = |inst: &mut Instance| {
                // SAFETY: `vr` points to `nvr` value references by this function's contract.
                let Some(vrs) = (unsafe { slice(vr, nvr) }) else { return null_argument(inst, func, "vr") };
                // SAFETY: `value` points to `nvr` elements by this function's contract.
                let Some(values) = (unsafe { slice(value, nvr) }) else {
                    return null_argument(inst, func, "value");
                };
                let values: Vec<_> = values.iter().map(|&x| $to_rust(x)).collect();
                inst.$method(vrs, &values)
            };
            // SAFETY: the importer's contract for `c`.
            unsafe { with_instance(c, func, body) }
        }
    };
}

setter!(
    /// `fmi2SetReal`.
    fmi2SetReal, f64, set_real, |x: f64| x
);
setter!(
    /// `fmi2SetInteger`.
    fmi2SetInteger, c_int, set_integer, |x: c_int| x
);
setter!(
    /// `fmi2SetBoolean`.
    fmi2SetBoolean, Boolean, set_boolean, |x: Boolean| x != 0
);

/// `fmi2SetString`: the strings are copied.
///
/// # Safety
/// `c` as for every function; `vr` and `value` are NULL or point to `nvr` elements; each string is NULL or
/// NUL-terminated.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetString(
    c: Component,
    vr: *const ValueReference,
    nvr: usize,
    value: *const FmiString,
) -> FmiStatus {
    let body = |inst: &mut Instance| {
        // SAFETY: `vr` points to `nvr` value references by this function's contract.
        let Some(vrs) = (unsafe { slice(vr, nvr) }) else { return null_argument(inst, "fmi2SetString", "vr") };
        // SAFETY: `value` points to `nvr` string pointers by this function's contract.
        let Some(ptrs) = (unsafe { slice(value, nvr) }) else {
            return null_argument(inst, "fmi2SetString", "value");
        };
        // SAFETY: each string is NULL or NUL-terminated and lives for the call.
        let values: Vec<Option<&str>> = ptrs.iter().map(|&p| unsafe { string(p) }).collect();
        inst.set_string(vrs, &values)
    };
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2SetString", body) }
}

// ---------------------------------------------------------------------------------------------------------------
// FMU state.

/// The state box behind a non-NULL `fmi2FMUstate`, if it carries this FMU's tag.
///
/// # Safety
/// `s` is non-NULL and was made by this FMU's `fmi2GetFMUstate` or `fmi2DeSerializeFMUstate`, not yet freed.
unsafe fn state_box<'a>(s: FmuState) -> Option<&'a mut StateBox> {
    // SAFETY: by this function's contract `s` came from `Box::into_raw` of a `StateBox`.
    let b = unsafe { &mut *(s as *mut StateBox) };
    (b.tag == STATE_TAG).then_some(b)
}

/// `fmi2GetFMUstate`: makes a new state if `*state` is NULL, else overwrites it.
///
/// # Safety
/// `c` as for every function; `state` is NULL or points to an `fmi2FMUstate` that is NULL or made by this FMU.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Component, state: *mut FmuState) -> FmiStatus {
    let body = |inst: &mut Instance| {
        if state.is_null() {
            return null_argument(inst, "fmi2GetFMUstate", "FMUstate");
        }
        let bytes = match inst.get_state("fmi2GetFMUstate") {
            Ok(b) => b,
            Err(s) => return s,
        };
        // SAFETY: `state` is non-NULL and points to an `fmi2FMUstate` by this function's contract.
        let current = unsafe { *state };
        if current.is_null() {
            let b = Box::new(StateBox { tag: STATE_TAG, bytes });
            // SAFETY: as above; writing the new pointer hands ownership to the importer.
            unsafe { *state = Box::into_raw(b) as FmuState };
        } else {
            // SAFETY: non-NULL and made by this FMU, by this function's contract.
            match unsafe { state_box(current) } {
                Some(b) => b.bytes = bytes,
                None => return inst.error("fmi2GetFMUstate: FMUstate was not made by this FMU"),
            }
        }
        Status::Ok
    };
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2GetFMUstate", body) }
}

/// `fmi2SetFMUstate`.
///
/// # Safety
/// `c` as for every function; `state` is NULL or made by this FMU and not freed.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetFMUstate(c: Component, state: FmuState) -> FmiStatus {
    let body = |inst: &mut Instance| {
        if state.is_null() {
            return null_argument(inst, "fmi2SetFMUstate", "FMUstate");
        }
        // SAFETY: non-NULL and made by this FMU, by this function's contract.
        match unsafe { state_box(state) } {
            Some(b) => inst.set_state(&b.bytes),
            None => inst.error("fmi2SetFMUstate: FMUstate was not made by this FMU"),
        }
    };
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2SetFMUstate", body) }
}

/// `fmi2FreeFMUstate`: NULL is ignored; `*state` becomes NULL.
///
/// # Safety
/// `c` as for every function; `state` is NULL or points to an `fmi2FMUstate` that is NULL or made by this FMU.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: Component, state: *mut FmuState) -> FmiStatus {
    let body = |inst: &mut Instance| {
        let status = inst.check_state_call("fmi2FreeFMUstate");
        if status != Status::Ok {
            return status;
        }
        // SAFETY: `state` is NULL or points to an `fmi2FMUstate`, by this function's contract.
        if state.is_null() || unsafe { (*state).is_null() } {
            return Status::Ok;
        }
        // SAFETY: as above, and `*state` is non-NULL and made by this FMU.
        let current = unsafe { *state };
        // SAFETY: non-NULL and made by this FMU.
        if unsafe { state_box(current) }.is_none() {
            return inst.error("fmi2FreeFMUstate: FMUstate was not made by this FMU");
        }
        // SAFETY: made by `Box::into_raw` of a `StateBox`; the importer gives up its use now.
        drop(unsafe { Box::from_raw(current as *mut StateBox) });
        // SAFETY: `state` is non-NULL and writable.
        unsafe { *state = std::ptr::null_mut() };
        Status::Ok
    };
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2FreeFMUstate", body) }
}

/// `fmi2SerializedFMUstateSize`.
///
/// # Safety
/// `c` as for every function; `state` is NULL or made by this FMU; `size` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(c: Component, state: FmuState, size: *mut usize) -> FmiStatus {
    let body = |inst: &mut Instance| {
        let status = inst.check_state_call("fmi2SerializedFMUstateSize");
        if status != Status::Ok {
            return status;
        }
        if state.is_null() || size.is_null() {
            return null_argument(inst, "fmi2SerializedFMUstateSize", "FMUstate or size");
        }
        // SAFETY: non-NULL and made by this FMU.
        match unsafe { state_box(state) } {
            Some(b) => {
                // SAFETY: `size` is non-NULL and writable.
                unsafe { *size = b.bytes.len() };
                Status::Ok
            }
            None => inst.error("fmi2SerializedFMUstateSize: FMUstate was not made by this FMU"),
        }
    };
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2SerializedFMUstateSize", body) }
}

/// `fmi2SerializeFMUstate`.
///
/// # Safety
/// `c` as for every function; `state` is NULL or made by this FMU; `serialized` is NULL or points to `size`
/// writable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: Component,
    state: FmuState,
    serialized: *mut c_char,
    size: usize,
) -> FmiStatus {
    let body = |inst: &mut Instance| {
        let status = inst.check_state_call("fmi2SerializeFMUstate");
        if status != Status::Ok {
            return status;
        }
        if state.is_null() {
            return null_argument(inst, "fmi2SerializeFMUstate", "FMUstate");
        }
        // SAFETY: non-NULL and made by this FMU.
        let Some(b) = (unsafe { state_box(state) }) else {
            return inst.error("fmi2SerializeFMUstate: FMUstate was not made by this FMU");
        };
        if size < b.bytes.len() {
            return inst.error(format!(
                "fmi2SerializeFMUstate: the buffer has {size} bytes, the state needs {}",
                b.bytes.len()
            ));
        }
        // SAFETY: `serialized` points to `size` writable bytes by this function's contract.
        let Some(out) = (unsafe { slice_mut(serialized as *mut u8, b.bytes.len()) }) else {
            return null_argument(inst, "fmi2SerializeFMUstate", "serializedState");
        };
        out.copy_from_slice(&b.bytes);
        Status::Ok
    };
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2SerializeFMUstate", body) }
}

/// `fmi2DeSerializeFMUstate`: checks the bytes and makes a new state.
///
/// # Safety
/// `c` as for every function; `serialized` is NULL or points to `size` bytes; `state` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: Component,
    serialized: *const c_char,
    size: usize,
    state: *mut FmuState,
) -> FmiStatus {
    let body = |inst: &mut Instance| {
        if state.is_null() {
            return null_argument(inst, "fmi2DeSerializeFMUstate", "FMUstate");
        }
        // SAFETY: `serialized` points to `size` bytes by this function's contract.
        let Some(bytes) = (unsafe { slice(serialized as *const u8, size) }) else {
            return null_argument(inst, "fmi2DeSerializeFMUstate", "serializedState");
        };
        let status = inst.check_state("fmi2DeSerializeFMUstate", bytes);
        if status != Status::Ok {
            return status;
        }
        let b = Box::new(StateBox { tag: STATE_TAG, bytes: bytes.to_vec() });
        // SAFETY: `state` is non-NULL and writable; ownership passes to the importer.
        unsafe { *state = Box::into_raw(b) as FmuState };
        Status::Ok
    };
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2DeSerializeFMUstate", body) }
}

// ---------------------------------------------------------------------------------------------------------------
// Capabilities this FMU does not have: logged, fmi2Error.

/// `fmi2GetDirectionalDerivative`: not supported (`providesDirectionalDerivative="false"`).
///
/// # Safety
/// `c` as for every function (module documentation); the arrays are not read.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: Component,
    _v_unknown_ref: *const ValueReference,
    _n_unknown: usize,
    _v_known_ref: *const ValueReference,
    _n_known: usize,
    _dv_known: *const f64,
    _dv_unknown: *mut f64,
) -> FmiStatus {
    let body = |inst: &mut Instance| {
        inst.unsupported("fmi2GetDirectionalDerivative", "providesDirectionalDerivative=\"false\"")
    };
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2GetDirectionalDerivative", body) }
}

/// `fmi2SetRealInputDerivatives`: not supported (`canInterpolateInputs="false"`).
///
/// # Safety
/// `c` as for every function (module documentation); the arrays are not read.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: Component,
    _vr: *const ValueReference,
    _nvr: usize,
    _order: *const c_int,
    _value: *const f64,
) -> FmiStatus {
    let body = |inst: &mut Instance| inst.unsupported("fmi2SetRealInputDerivatives", "canInterpolateInputs=\"false\"");
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2SetRealInputDerivatives", body) }
}

/// `fmi2GetRealOutputDerivatives`: not supported (`maxOutputDerivativeOrder="0"`).
///
/// # Safety
/// `c` as for every function (module documentation); the arrays are not read.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: Component,
    _vr: *const ValueReference,
    _nvr: usize,
    _order: *const c_int,
    _value: *mut f64,
) -> FmiStatus {
    let body = |inst: &mut Instance| inst.unsupported("fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder=\"0\"");
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2GetRealOutputDerivatives", body) }
}

// ---------------------------------------------------------------------------------------------------------------
// Co-simulation: stepping and status.

/// `fmi2DoStep`.
///
/// # Safety
/// `c` as for every function (module documentation).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(
    c: Component,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior_to_current_point: Boolean,
) -> FmiStatus {
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2DoStep", |inst| inst.do_step(current_communication_point, communication_step_size)) }
}

/// `fmi2CancelStep`: never allowed, as `fmi2DoStep` never returns `fmi2Pending`.
///
/// # Safety
/// `c` as for every function (module documentation).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2CancelStep(c: Component) -> FmiStatus {
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2CancelStep", Instance::cancel_step) }
}

/// `fmi2GetStatus`.
///
/// # Safety
/// `c` as for every function; `value` is not written.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStatus(c: Component, kind: c_int, _value: *mut FmiStatus) -> FmiStatus {
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2GetStatus", |inst| inst.get_other_status("fmi2GetStatus", kind)) }
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime`.
///
/// # Safety
/// `c` as for every function; `value` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealStatus(c: Component, kind: c_int, value: *mut f64) -> FmiStatus {
    let body = |inst: &mut Instance| {
        if value.is_null() {
            return null_argument(inst, "fmi2GetRealStatus", "value");
        }
        let mut x = 0.0;
        let status = inst.get_real_status(kind, &mut x);
        if status == Status::Ok {
            // SAFETY: non-NULL and writable by this function's contract.
            unsafe { *value = x };
        }
        status
    };
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2GetRealStatus", body) }
}

/// `fmi2GetIntegerStatus`: no kind has an Integer value.
///
/// # Safety
/// `c` as for every function; `value` is not written.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetIntegerStatus(c: Component, kind: c_int, _value: *mut c_int) -> FmiStatus {
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2GetIntegerStatus", |inst| inst.get_other_status("fmi2GetIntegerStatus", kind)) }
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated`.
///
/// # Safety
/// `c` as for every function; `value` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBooleanStatus(c: Component, kind: c_int, value: *mut Boolean) -> FmiStatus {
    let body = |inst: &mut Instance| {
        if value.is_null() {
            return null_argument(inst, "fmi2GetBooleanStatus", "value");
        }
        let mut x = false;
        let status = inst.get_boolean_status(kind, &mut x);
        if status == Status::Ok {
            // SAFETY: non-NULL and writable by this function's contract.
            unsafe { *value = x as Boolean };
        }
        status
    };
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2GetBooleanStatus", body) }
}

/// `fmi2GetStringStatus`: no kind has a String value.
///
/// # Safety
/// `c` as for every function; `value` is not written.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStringStatus(c: Component, kind: c_int, _value: *mut FmiString) -> FmiStatus {
    // SAFETY: the importer's contract for `c`.
    unsafe { with_instance(c, "fmi2GetStringStatus", |inst| inst.get_other_status("fmi2GetStringStatus", kind)) }
}

#[cfg(test)]
mod tests;

// ---------------------------------------------------------------------------------------------------------------
// A safe Rust caller of the C ABI, for benchmarks and tests.

/// An FMU instance driven through the exported C functions, exactly as an importer calls them (minus the
/// `dlsym` lookup): the benchmark of the FMI layer and the in-process C-ABI tests use it, so that their code
/// needs no `unsafe`. It has no logger (stable Rust cannot define the variadic callback).
#[derive(Debug)]
pub struct CApiInstance {
    c: Component,
}

/// Converts an `fmi2Status` integer into [`Status`].
pub fn status_from_c(s: FmiStatus) -> Status {
    match s {
        0 => Status::Ok,
        1 => Status::Warning,
        2 => Status::Discard,
        3 => Status::Error,
        4 => Status::Fatal,
        _ => Status::Pending,
    }
}

impl CApiInstance {
    /// `fmi2Instantiate` for co-simulation with this FMU's GUID; `None` when it refuses.
    pub fn instantiate(name: &str, resource_location: Option<&str>) -> Option<Self> {
        let name = CString::new(name).ok()?;
        let guid = CString::new(crate::description::guid()).ok()?;
        let resources = resource_location.map(CString::new).transpose().ok()?;
        let f = CallbackFunctions {
            logger: None,
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: std::ptr::null_mut(),
        };
        let resources_ptr = resources.as_ref().map_or(std::ptr::null(), |r| r.as_ptr());
        // SAFETY: every string is NUL-terminated and lives for the call; `f` is a valid callback struct.
        let c = unsafe { fmi2Instantiate(name.as_ptr(), 1, guid.as_ptr(), resources_ptr, &f, 0, 0) };
        (!c.is_null()).then_some(CApiInstance { c })
    }

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(&mut self, start_time: f64, stop_time: Option<f64>) -> Status {
        let (defined, stop) = stop_time.map_or((0, 0.0), |s| (1, s));
        // SAFETY: `self.c` is a live component owned by this value.
        status_from_c(unsafe { fmi2SetupExperiment(self.c, 0, 0.0, start_time, defined, stop) })
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self) -> Status {
        // SAFETY: `self.c` is a live component owned by this value.
        status_from_c(unsafe { fmi2EnterInitializationMode(self.c) })
    }

    /// `fmi2ExitInitializationMode`.
    pub fn exit_initialization_mode(&mut self) -> Status {
        // SAFETY: `self.c` is a live component owned by this value.
        status_from_c(unsafe { fmi2ExitInitializationMode(self.c) })
    }

    /// `fmi2SetReal`.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Status {
        assert_eq!(vrs.len(), values.len());
        // SAFETY: both arrays have `vrs.len()` elements; `self.c` is live.
        status_from_c(unsafe { fmi2SetReal(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) })
    }

    /// `fmi2GetReal`.
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> Status {
        assert_eq!(vrs.len(), out.len());
        // SAFETY: both arrays have `vrs.len()` elements; `self.c` is live.
        status_from_c(unsafe { fmi2GetReal(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) })
    }

    /// `fmi2SetString`.
    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Status {
        assert_eq!(vrs.len(), values.len());
        let Ok(owned) = values.iter().map(|v| CString::new(*v)).collect::<Result<Vec<_>, _>>() else {
            return Status::Error;
        };
        let ptrs: Vec<FmiString> = owned.iter().map(|s| s.as_ptr()).collect();
        // SAFETY: both arrays have `vrs.len()` elements and the strings live for the call; `self.c` is live.
        status_from_c(unsafe { fmi2SetString(self.c, vrs.as_ptr(), vrs.len(), ptrs.as_ptr()) })
    }

    /// `fmi2DoStep`.
    pub fn do_step(&mut self, t: f64, h: f64) -> Status {
        // SAFETY: `self.c` is a live component owned by this value.
        status_from_c(unsafe { fmi2DoStep(self.c, t, h, 1) })
    }
}

impl Drop for CApiInstance {
    fn drop(&mut self) {
        // SAFETY: `self.c` is live and not used after this call.
        unsafe { fmi2FreeInstance(self.c) }
    }
}
