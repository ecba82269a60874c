//! Inquiry, instantiation and logging: `fmi2GetTypesPlatform` … `fmi2SetDebugLogging`.

use super::*;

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
                knuckle::spec::Configuration::all().map(knuckle::fmi::guid).collect::<Vec<_>>().join(", ")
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
