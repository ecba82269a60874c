//! A minimal importer of the C API in Rust, for the tests and benchmarks: instantiate
//! (no logger), set values by name, initialize, step, read values by name. It calls the
//! exported `extern "C"` functions exactly as an importer does.

use std::ffi::CString;

use knuckle::fmi::variables::by_name;
use knuckle::spec::Configuration;

use crate::*;

/// One instance driven through the C functions.
pub struct Importer {
    /// The component.
    pub c: Fmi2Component,
    _callbacks: Box<CallbackFunctions>,
}

fn vr(name: &str) -> Fmi2ValueReference {
    by_name(name).unwrap_or_else(|| panic!("no variable `{name}`")).value_reference
}

/// The value references of `names`, looked up once.
pub fn value_references(names: &[&str]) -> Vec<Fmi2ValueReference> {
    names.iter().map(|n| vr(n)).collect()
}

impl Importer {
    /// An instance of the description of `configuration`, instantiated (not initialized).
    pub fn new(configuration: Configuration) -> Importer {
        let callbacks = Box::new(CallbackFunctions {
            logger: None,
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: std::ptr::null_mut(),
        });
        let guid = CString::new(knuckle::fmi::guid(configuration)).unwrap();
        // SAFETY: valid strings and callbacks that outlive the instance.
        let c = unsafe {
            fmi2Instantiate(c"test".as_ptr(), FMI2_CO_SIMULATION, guid.as_ptr(), std::ptr::null(), &*callbacks, 0, 0)
        };
        assert!(!c.is_null(), "instantiated");
        Importer { c, _callbacks: callbacks }
    }

    /// Sets reals by name; returns the status.
    pub fn set(&mut self, values: &[(&str, f64)]) -> Fmi2Status {
        let vrs: Vec<_> = values.iter().map(|(n, _)| vr(n)).collect();
        let v: Vec<_> = values.iter().map(|(_, v)| *v).collect();
        // SAFETY: arrays of equal length.
        unsafe { fmi2SetReal(self.c, vrs.as_ptr(), vrs.len(), v.as_ptr()) }
    }

    /// Reads reals by name.
    pub fn get(&mut self, names: &[&str]) -> Vec<f64> {
        let vrs = value_references(names);
        let mut v = vec![f64::NAN; vrs.len()];
        self.get_into(&vrs, &mut v);
        v
    }

    /// Reads reals by value reference into `values`, as an importer does each step.
    pub fn get_into(&mut self, vrs: &[Fmi2ValueReference], values: &mut [f64]) {
        assert_eq!(vrs.len(), values.len());
        // SAFETY: arrays of equal length.
        let status = unsafe { fmi2GetReal(self.c, vrs.as_ptr(), vrs.len(), values.as_mut_ptr()) };
        assert_eq!(status, FMI2_OK, "fmi2GetReal");
    }

    /// Sets up from t = 0, sets `parameters`, initializes.
    pub fn initialize(&mut self, parameters: &[(&str, f64)]) {
        // SAFETY: a live component.
        unsafe {
            assert_eq!(fmi2SetupExperiment(self.c, 0, 0.0, 0.0, 0, 0.0), FMI2_OK);
            assert_eq!(fmi2EnterInitializationMode(self.c), FMI2_OK);
        }
        assert_eq!(self.set(parameters), FMI2_OK);
        // SAFETY: a live component.
        assert_eq!(unsafe { fmi2ExitInitializationMode(self.c) }, FMI2_OK, "initialized");
    }

    /// One `fmi2DoStep`.
    pub fn step(&mut self, t: f64, h: f64) -> Fmi2Status {
        // SAFETY: a live component.
        unsafe { fmi2DoStep(self.c, t, h, 1) }
    }
}

impl Drop for Importer {
    fn drop(&mut self) {
        // SAFETY: freed once.
        unsafe { fmi2FreeInstance(self.c) }
    }
}

/// Lab test 1's start values: the short crane with 16 kg at θ2 = 30.2°, θ3 = −90.5°.
pub fn lab_test_1() -> [(&'static str, f64); 4] {
    [
        ("m0", 16.0),
        ("input_theta1_init", 0.0),
        ("input_theta2_init", 30.2f64.to_radians()),
        ("input_theta3_init", (-90.5f64).to_radians()),
    ]
}
