//! Getting and setting values: `fmi2GetReal` … `fmi2SetString`.

use super::*;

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
