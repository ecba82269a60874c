//! FMU states (`fmi2GetFMUstate` … `fmi2DeSerializeFMUstate`) and directional derivatives (not supported).

use super::*;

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
