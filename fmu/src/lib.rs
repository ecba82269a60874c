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

// The C functions, by the FMI 2.0 standard's sections, all at the crate's root.
mod cosimulation;
mod fmu_state;
mod lifecycle;
mod state_machine;
mod values;
pub use cosimulation::*;
pub use fmu_state::*;
pub use lifecycle::*;
pub use state_machine::*;
pub use values::*;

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

/// The refusal of a call knuckle's FMU does not support (its capability flags say so).
fn unsupported(what: &str) -> Refusal {
    Refusal { status: Status::Error, message: format!("knuckle's FMU does not provide {what}") }
}
