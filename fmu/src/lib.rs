//! knuckle's crane as an FMI 2.0 co-simulation FMU: the 34 common and co-simulation
//! functions of the FMI 2.0 C API, each a thin layer over [`knuckle::fmi::instance::Instance`].
//!
//! Every function catches panics (a panic is reported through the logger as fatal and
//! the instance refuses further calls but `fmi2FreeInstance`); every refusal is logged
//! with its reason. There is no global state: a component is a boxed [`Component`], and
//! instances are independent (and `Send`: importers may step them from any thread, one
//! call at a time per instance, as FMI requires). Build the archive with `knuckle fmu`.
#![allow(non_snake_case)]
#![deny(unsafe_op_in_unsafe_fn)]

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use knuckle::fmi::instance::{Instance, Outcome, Refusal, Status};
use knuckle::fmi::state::SavedState;

pub mod harness;

/// `fmi2Component`.
pub type Fmi2Component = *mut c_void;
/// `fmi2FMUstate`.
pub type Fmi2FmuState = *mut c_void;
/// `fmi2Status` (a C `int`).
pub type Fmi2Status = c_int;
/// `fmi2Boolean` (a C `int`).
pub type Fmi2Boolean = c_int;
/// `fmi2ValueReference`.
pub type Fmi2ValueReference = u32;

/// `fmi2OK`.
pub const FMI2_OK: Fmi2Status = 0;
/// `fmi2Warning`.
pub const FMI2_WARNING: Fmi2Status = 1;
/// `fmi2Discard`.
pub const FMI2_DISCARD: Fmi2Status = 2;
/// `fmi2Error`.
pub const FMI2_ERROR: Fmi2Status = 3;
/// `fmi2Fatal`.
pub const FMI2_FATAL: Fmi2Status = 4;
/// `fmi2CoSimulation` of `fmi2Type`.
pub const FMI2_CO_SIMULATION: c_int = 1;

/// `fmi2CallbackLogger`: variadic; called with the message as its format (`%` doubled).
pub type Logger = Option<
    unsafe extern "C" fn(
        env: *mut c_void,
        instance_name: *const c_char,
        status: Fmi2Status,
        category: *const c_char,
        message: *const c_char,
        ...
    ),
>;

/// `fmi2CallbackFunctions`.
#[repr(C)]
pub struct CallbackFunctions {
    /// The logger.
    pub logger: Logger,
    /// `allocateMemory` (unused: the FMU allocates with Rust's allocator).
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// `freeMemory` (unused).
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// `stepFinished` (unused: steps are synchronous).
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, Fmi2Status)>,
    /// `componentEnvironment`, passed back to the logger.
    pub component_environment: *mut c_void,
}

/// One instance behind an `fmi2Component`.
pub struct Component {
    /// The instance.
    pub instance: Instance,
    logger: Logger,
    environment: *mut c_void,
    name: CString,
    logging_on: bool,
    /// The strings last returned by `fmi2GetString`, alive until the next call.
    strings: Vec<CString>,
    /// A panic was caught: every call but `fmi2FreeInstance` is refused.
    broken: bool,
}

// SAFETY: `environment` is the importer's opaque pointer, only passed back to its
// logger; the importer calls one instance from one thread at a time (FMI 2, 2.1.3).
unsafe impl Send for Component {}

const _: () = {
    const fn send<T: Send>() {}
    send::<Instance>();
};

fn status_code(s: Status) -> Fmi2Status {
    match s {
        Status::Ok => FMI2_OK,
        Status::Warning => FMI2_WARNING,
        Status::Discard => FMI2_DISCARD,
        Status::Error => FMI2_ERROR,
        Status::Fatal => FMI2_FATAL,
    }
}

fn c_string(s: &str) -> CString {
    CString::new(s.replace('\0', " ")).expect("no NUL left")
}

/// Logs `message` through `logger` (if any).
fn log(logger: Logger, env: *mut c_void, name: &CStr, status: Status, message: &str) {
    let Some(logger) = logger else { return };
    let category = match status {
        Status::Ok => c"logCalls",
        Status::Warning => c"logStatusWarning",
        Status::Discard | Status::Error => c"logStatusError",
        Status::Fatal => c"logStatusFatal",
    };
    // The message is the format itself, its `%` doubled: a logger that formats (as FMI
    // 2 says it does) prints it as it is, and so does one that prints the format
    // unformatted (as Python ctypes loggers do).
    let text = c_string(&message.replace('%', "%%"));
    // SAFETY: the importer's logger, with the arguments FMI 2 defines; the format has
    // no conversion, so no variadic argument is read.
    unsafe { logger(env, name.as_ptr(), status_code(status), category.as_ptr(), text.as_ptr()) };
}

impl Component {
    fn flush(&mut self) {
        for (status, message) in std::mem::take(&mut self.instance.messages) {
            if status > Status::Ok || self.logging_on {
                log(self.logger, self.environment, &self.name, status, &message);
            }
        }
    }
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic".into())
}

/// Runs `f` on the component behind `c`: panics caught, refusals and queued messages
/// logged, the status returned as FMI's code.
///
/// # Safety
/// `c` is NULL or a component from `fmi2Instantiate` not yet freed.
unsafe fn with(c: Fmi2Component, call: &str, f: impl FnOnce(&mut Component) -> Outcome) -> Fmi2Status {
    if c.is_null() {
        return FMI2_ERROR;
    }
    // SAFETY: by the caller's contract.
    let component = unsafe { &mut *(c as *mut Component) };
    if component.broken {
        log(
            component.logger,
            component.environment,
            &component.name,
            Status::Error,
            &format!("{call}: refused, the instance failed fatally before (free it)"),
        );
        return FMI2_ERROR;
    }
    let outcome = catch_unwind(AssertUnwindSafe(|| f(component)));
    let status = match outcome {
        Ok(Ok(s)) => s,
        Ok(Err(Refusal { status, message })) => {
            component.instance.messages.push((status, format!("{call}: {message}")));
            status
        }
        Err(p) => {
            component.broken = true;
            component.instance.messages.push((Status::Fatal, format!("{call}: internal error: {}", panic_text(&*p))));
            Status::Fatal
        }
    };
    component.flush();
    status_code(status)
}

/// A slice from a C array, empty for n = 0 (whatever the pointer).
///
/// # Safety
/// `p` points to `n` valid values when n > 0.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Result<&'a [T], Refusal> {
    if n == 0 {
        Ok(&[])
    } else if p.is_null() {
        Err(Refusal { status: Status::Error, message: "a NULL array".into() })
    } else {
        // SAFETY: by the caller's contract.
        Ok(unsafe { std::slice::from_raw_parts(p, n) })
    }
}

/// A mutable slice from a C array, empty for n = 0.
///
/// # Safety
/// `p` points to `n` writable values when n > 0.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Result<&'a mut [T], Refusal> {
    if n == 0 {
        Ok(&mut [])
    } else if p.is_null() {
        Err(Refusal { status: Status::Error, message: "a NULL array".into() })
    } else {
        // SAFETY: by the caller's contract.
        Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
    }
}

fn worst(a: Status, b: Status) -> Status {
    a.max(b)
}

// ---------------------------------------------------------------------------------------
// Inquiry, instantiation, logging.

/// `fmi2GetTypesPlatform`.
#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2Instantiate`: NULL for a wrong GUID, a type other than co-simulation, or NULL
/// callbacks, with the reason logged where a logger is given.
///
/// # Safety
/// The strings are NULL or NUL-terminated; `functions` is NULL or valid for the
/// instance's life.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    fmu_guid: *const c_char,
    _fmu_resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: Fmi2Boolean,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    let result = catch_unwind(|| {
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        // SAFETY: by the caller's contract.
        let f = unsafe { &*functions };
        let text = |p: *const c_char| {
            // SAFETY: NULL or NUL-terminated, by the caller's contract.
            (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
        };
        let name = text(instance_name).unwrap_or_default();
        let c_name = c_string(&name);
        let fail = |message: String| {
            log(f.logger, f.component_environment, &c_name, Status::Error, &format!("fmi2Instantiate: {message}"));
            std::ptr::null_mut()
        };
        if fmu_type != FMI2_CO_SIMULATION {
            return fail(format!(
                "fmuType {fmu_type}: knuckle's FMU is co-simulation only (fmi2CoSimulation = {FMI2_CO_SIMULATION})"
            ));
        }
        let guid = text(fmu_guid).unwrap_or_default();
        let Some(configuration) = knuckle::fmi::configuration_of(&guid) else {
            return fail(format!(
                "GUID {guid} is not this library's (its descriptions have {}); rebuild the archive with `knuckle fmu`",
                knuckle::specs::knuckle_boom::Configuration::ALL
                    .iter()
                    .map(|&c| knuckle::fmi::guid(c))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        };
        let component = Component {
            instance: Instance::new(&name, configuration),
            logger: f.logger,
            environment: f.component_environment,
            name: c_name,
            logging_on: logging_on != 0,
            strings: Vec::new(),
            broken: false,
        };
        Box::into_raw(Box::new(component)) as Fmi2Component
    });
    result.unwrap_or(std::ptr::null_mut())
}

/// `fmi2FreeInstance`.
///
/// # Safety
/// `c` is NULL or a component from `fmi2Instantiate`, freed once.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
    if !c.is_null() {
        // SAFETY: by the caller's contract.
        let _ = catch_unwind(|| drop(unsafe { Box::from_raw(c as *mut Component) }));
    }
}

/// `fmi2SetDebugLogging`: with logging on, every call that changes the simulation is
/// logged (category `logCalls`); warnings and errors are logged always.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Fmi2Component,
    logging_on: Fmi2Boolean,
    _n_categories: usize,
    _categories: *const *const c_char,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe {
        with(c, "fmi2SetDebugLogging", |fmu| {
            fmu.logging_on = logging_on != 0;
            Ok(Status::Ok)
        })
    }
}

// ---------------------------------------------------------------------------------------
// The state machine.

/// `fmi2SetupExperiment`: the start time; a defined tolerance becomes the solver's
/// relative tolerance unless the parameter `relativeTolerance` is set.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Fmi2Component,
    tolerance_defined: Fmi2Boolean,
    tolerance: f64,
    start_time: f64,
    stop_time_defined: Fmi2Boolean,
    stop_time: f64,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe {
        with(c, "fmi2SetupExperiment", |fmu| {
            if tolerance_defined != 0 {
                fmu.instance.default_tolerance(tolerance)?;
            }
            fmu.instance.setup_experiment(start_time, (stop_time_defined != 0).then_some(stop_time))
        })
    }
}

/// `fmi2EnterInitializationMode`.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2EnterInitializationMode", |fmu| fmu.instance.enter_initialization()) }
}

/// `fmi2ExitInitializationMode`: builds and validates the model (errors name the
/// parameter) and starts the simulation.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2ExitInitializationMode", |fmu| fmu.instance.exit_initialization()) }
}

/// `fmi2Terminate`.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2Terminate", |fmu| fmu.instance.terminate()) }
}

/// `fmi2Reset`: every variable back to its start value, as after instantiation.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2Reset", |fmu| fmu.instance.reset()) }
}

// ---------------------------------------------------------------------------------------
// Getting and setting values.

/// `fmi2GetReal`.
///
/// # Safety
/// `c` is a live component; the arrays hold `nvr` values.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut f64,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe {
        with(c, "fmi2GetReal", |fmu| {
            let (vr, value) = (slice(vr, nvr)?, slice_mut(value, nvr)?);
            for (r, v) in vr.iter().zip(value) {
                *v = fmu.instance.get_real(*r)?;
            }
            Ok(Status::Ok)
        })
    }
}

/// `fmi2SetReal`: parameters before the end of initialization, inputs any time; a
/// set-point outside −1..1 is clamped with a warning.
///
/// # Safety
/// `c` is a live component; the arrays hold `nvr` values.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const f64,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe {
        with(c, "fmi2SetReal", |fmu| {
            let (vr, value) = (slice(vr, nvr)?, slice(value, nvr)?);
            let mut status = Status::Ok;
            for (r, v) in vr.iter().zip(value) {
                status = worst(status, fmu.instance.set_real(*r, *v)?);
            }
            Ok(status)
        })
    }
}

fn no_variables(kind: &str, vr: &[Fmi2ValueReference]) -> Outcome {
    match vr.first() {
        None => Ok(Status::Ok),
        Some(r) => {
            Err(Refusal { status: Status::Error, message: format!("no {kind} variable with value reference {r}") })
        }
    }
}

/// `fmi2GetInteger`: the FMU has no Integer variables.
///
/// # Safety
/// `c` is a live component; the arrays hold `nvr` values.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    _value: *mut c_int,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2GetInteger", |_| no_variables("Integer", slice(vr, nvr)?)) }
}

/// `fmi2SetInteger`: the FMU has no Integer variables.
///
/// # Safety
/// `c` is a live component; the arrays hold `nvr` values.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    _value: *const c_int,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2SetInteger", |_| no_variables("Integer", slice(vr, nvr)?)) }
}

/// `fmi2GetBoolean`: the stop flags.
///
/// # Safety
/// `c` is a live component; the arrays hold `nvr` values.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe {
        with(c, "fmi2GetBoolean", |fmu| {
            let (vr, value) = (slice(vr, nvr)?, slice_mut(value, nvr)?);
            for (r, v) in vr.iter().zip(value) {
                *v = fmu.instance.get_boolean(*r)? as Fmi2Boolean;
            }
            Ok(Status::Ok)
        })
    }
}

/// `fmi2SetBoolean`: the FMU's Booleans are outputs.
///
/// # Safety
/// `c` is a live component; the arrays hold `nvr` values.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    _value: *const Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2SetBoolean", |_| no_variables("settable Boolean", slice(vr, nvr)?)) }
}

/// `fmi2GetString`: the strings stay valid until the next call on the instance.
///
/// # Safety
/// `c` is a live component; the arrays hold `nvr` values.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut *const c_char,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe {
        with(c, "fmi2GetString", |fmu| {
            let (vr, value) = (slice(vr, nvr)?, slice_mut(value, nvr)?);
            fmu.strings.clear();
            for r in vr {
                let s = fmu.instance.get_string(*r)?;
                fmu.strings.push(c_string(&s));
            }
            for (v, s) in value.iter_mut().zip(&fmu.strings) {
                *v = s.as_ptr();
            }
            Ok(Status::Ok)
        })
    }
}

/// `fmi2SetString`: `configuration` and `loadKind`.
///
/// # Safety
/// `c` is a live component; the arrays hold `nvr` values, each string NUL-terminated.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const *const c_char,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe {
        with(c, "fmi2SetString", |fmu| {
            let (vr, value) = (slice(vr, nvr)?, slice(value, nvr)?);
            for (r, v) in vr.iter().zip(value) {
                if v.is_null() {
                    return Err(Refusal {
                        status: Status::Error,
                        message: format!("a NULL string for value reference {r}"),
                    });
                }
                // SAFETY: NUL-terminated by the caller's contract.
                let s = CStr::from_ptr(*v).to_string_lossy().into_owned();
                fmu.instance.set_string(*r, &s)?;
            }
            Ok(Status::Ok)
        })
    }
}

// ---------------------------------------------------------------------------------------
// FMU states.

/// Puts `saved` into `*state`: a new state if it is NULL, else the one it points to
/// overwritten (as `fmi2GetFMUstate` and `fmi2DeSerializeFMUstate` do).
///
/// # Safety
/// `state` is non-NULL and points to NULL or to a state of this FMU.
unsafe fn store_state(state: *mut Fmi2FmuState, saved: SavedState) {
    // SAFETY: by the caller's contract.
    unsafe {
        if (*state).is_null() {
            *state = Box::into_raw(Box::new(saved)) as Fmi2FmuState;
        } else {
            *(*state as *mut SavedState) = saved;
        }
    }
}

/// `fmi2GetFMUstate`: a new state, or the one `*state` points to overwritten.
///
/// # Safety
/// `c` is a live component; `state` points to NULL or to a state of this FMU.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe {
        with(c, "fmi2GetFMUstate", |fmu| {
            if state.is_null() {
                return Err(Refusal { status: Status::Error, message: "a NULL state pointer".into() });
            }
            store_state(state, fmu.instance.save()?);
            Ok(Status::Ok)
        })
    }
}

/// `fmi2SetFMUstate`.
///
/// # Safety
/// `c` is a live component; `state` is a state of this FMU.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: Fmi2Component, state: Fmi2FmuState) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe {
        with(c, "fmi2SetFMUstate", |fmu| {
            if state.is_null() {
                return Err(Refusal { status: Status::Error, message: "a NULL state".into() });
            }
            fmu.instance.restore(&*(state as *const SavedState))
        })
    }
}

/// `fmi2FreeFMUstate`: frees `*state` and sets it to NULL.
///
/// # Safety
/// `c` is a live component; `state` points to NULL or to a state of this FMU.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe {
        with(c, "fmi2FreeFMUstate", |_| {
            if !state.is_null() && !(*state).is_null() {
                drop(Box::from_raw(*state as *mut SavedState));
                *state = std::ptr::null_mut();
            }
            Ok(Status::Ok)
        })
    }
}

/// `fmi2SerializedFMUstateSize`.
///
/// # Safety
/// `c` is a live component; `state` is a state of this FMU; `size` is writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: Fmi2Component,
    state: Fmi2FmuState,
    size: *mut usize,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe {
        with(c, "fmi2SerializedFMUstateSize", |_| {
            if state.is_null() || size.is_null() {
                return Err(Refusal { status: Status::Error, message: "a NULL state or size".into() });
            }
            *size = (*(state as *const SavedState)).to_bytes().len();
            Ok(Status::Ok)
        })
    }
}

/// `fmi2SerializeFMUstate`.
///
/// # Safety
/// `c` is a live component; `state` is a state of this FMU; `bytes` holds `size` bytes.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: Fmi2Component,
    state: Fmi2FmuState,
    bytes: *mut u8,
    size: usize,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe {
        with(c, "fmi2SerializeFMUstate", |_| {
            if state.is_null() {
                return Err(Refusal { status: Status::Error, message: "a NULL state".into() });
            }
            let data = (*(state as *const SavedState)).to_bytes();
            if size < data.len() {
                return Err(Refusal {
                    status: Status::Error,
                    message: format!("a buffer of {size} bytes for a state of {}", data.len()),
                });
            }
            slice_mut(bytes, data.len())?.copy_from_slice(&data);
            Ok(Status::Ok)
        })
    }
}

/// `fmi2DeSerializeFMUstate`: a new state, or the one `*state` points to overwritten.
///
/// # Safety
/// `c` is a live component; `bytes` holds `size` bytes; `state` points to NULL or to a
/// state of this FMU.
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: Fmi2Component,
    bytes: *const u8,
    size: usize,
    state: *mut Fmi2FmuState,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe {
        with(c, "fmi2DeSerializeFMUstate", |_| {
            if state.is_null() {
                return Err(Refusal { status: Status::Error, message: "a NULL state pointer".into() });
            }
            let saved = SavedState::from_bytes(slice(bytes, size)?)
                .map_err(|e| Refusal { status: Status::Error, message: e.to_string() })?;
            store_state(state, saved);
            Ok(Status::Ok)
        })
    }
}

/// `fmi2GetDirectionalDerivative`: not provided (`providesDirectionalDerivative="false"`).
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: Fmi2Component,
    _unknown: *const Fmi2ValueReference,
    _n_unknown: usize,
    _known: *const Fmi2ValueReference,
    _n_known: usize,
    _dv_known: *const f64,
    _dv_unknown: *mut f64,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2GetDirectionalDerivative", |_| Err(unsupported("directional derivatives"))) }
}

fn unsupported(what: &str) -> Refusal {
    Refusal { status: Status::Error, message: format!("knuckle's FMU does not provide {what}") }
}

// ---------------------------------------------------------------------------------------
// Co-simulation.

/// `fmi2SetRealInputDerivatives`: not supported (`canInterpolateInputs="false"`).
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _nvr: usize,
    _order: *const c_int,
    _value: *const f64,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2SetRealInputDerivatives", |_| Err(unsupported("input interpolation"))) }
}

/// `fmi2GetRealOutputDerivatives`: not supported (`maxOutputDerivativeOrder="0"`).
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _nvr: usize,
    _order: *const c_int,
    _value: *mut f64,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2GetRealOutputDerivatives", |_| Err(unsupported("output derivatives"))) }
}

/// `fmi2DoStep`: advances from `current` (the time reached) by `h` > 0, synchronously.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: Fmi2Component,
    current: f64,
    h: f64,
    _no_set_fmu_state_prior: Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe {
        with(c, "fmi2DoStep", |fmu| {
            if fmu.logging_on {
                fmu.instance.messages.push((Status::Ok, format!("fmi2DoStep from t = {current} s by {h} s")));
            }
            fmu.instance.do_step(current, h)
        })
    }
}

/// `fmi2CancelStep`: steps are synchronous, there is nothing to cancel.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2CancelStep", |_| Err(unsupported("asynchronous steps to cancel"))) }
}

/// `fmi2GetStatus`: steps are synchronous, no status is pending.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: Fmi2Component, _kind: c_int, _value: *mut Fmi2Status) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2GetStatus", |_| Ok(Status::Discard)) }
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime` (2) is the time reached.
///
/// # Safety
/// `c` is a live component; `value` is writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: Fmi2Component, kind: c_int, value: *mut f64) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe {
        with(c, "fmi2GetRealStatus", |fmu| {
            if kind != 2 || value.is_null() {
                return Ok(Status::Discard);
            }
            *value = fmu.instance.time();
            Ok(Status::Ok)
        })
    }
}

/// `fmi2GetIntegerStatus`: none.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(c: Fmi2Component, _kind: c_int, _value: *mut c_int) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2GetIntegerStatus", |_| Ok(Status::Discard)) }
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated` (3) is false: the FMU never ends a
/// simulation itself.
///
/// # Safety
/// `c` is a live component; `value` is writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(c: Fmi2Component, kind: c_int, value: *mut Fmi2Boolean) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe {
        with(c, "fmi2GetBooleanStatus", |_| {
            if kind != 3 || value.is_null() {
                return Ok(Status::Discard);
            }
            *value = 0;
            Ok(Status::Ok)
        })
    }
}

/// `fmi2GetStringStatus`: none.
///
/// # Safety
/// `c` is a live component.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(c: Fmi2Component, _kind: c_int, _value: *mut *const c_char) -> Fmi2Status {
    // SAFETY: by the caller's contract.
    unsafe { with(c, "fmi2GetStringStatus", |_| Ok(Status::Discard)) }
}
