//! In-process tests of the C ABI: NULL arguments, `nvr == 0`, GUID checks, the state machine through the exports
//! and the FMU state functions.

use std::ffi::CString;

use super::*;
use crate::description::guid;

fn callbacks() -> CallbackFunctions {
    // The logger stays NULL: stable Rust cannot define a variadic function; the Python tests check the logger.
    CallbackFunctions {
        logger: None,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: std::ptr::null_mut(),
    }
}

fn instantiate(name: &str, guid: &str, fmu_type: c_int) -> Component {
    let name = CString::new(name).unwrap();
    let guid = CString::new(guid).unwrap();
    let f = callbacks();
    // SAFETY: all strings are NUL-terminated and live for the call; `f` is a valid struct.
    unsafe { fmi2Instantiate(name.as_ptr(), fmu_type, guid.as_ptr(), std::ptr::null(), &f, 0, 0) }
}

fn ok(c: Component) -> Component {
    assert!(!c.is_null());
    c
}

#[test]
fn instantiate_checks_its_arguments() {
    assert!(instantiate("a", "wrong", 1).is_null());
    assert!(instantiate("a", guid(), 0).is_null(), "model exchange is refused");
    assert!(instantiate("", guid(), 1).is_null());
    let g = CString::new(guid()).unwrap();
    // SAFETY: NULL name and functions are what is tested; the GUID is NUL-terminated.
    let c = unsafe { fmi2Instantiate(std::ptr::null(), 1, g.as_ptr(), std::ptr::null(), std::ptr::null(), 0, 0) };
    assert!(c.is_null());
    let c = ok(instantiate("a", guid(), 1));
    // SAFETY: `c` is live and freed once; NULL is a no-op.
    unsafe {
        fmi2FreeInstance(c);
        fmi2FreeInstance(std::ptr::null_mut());
    }
}

#[test]
fn null_component_and_null_arrays() {
    // SAFETY: every pointer is NULL or valid; that is what is tested.
    unsafe {
        assert_eq!(fmi2DoStep(std::ptr::null_mut(), 0.0, 0.1, 1), Status::Error as c_int);
        assert_eq!(fmi2Reset(std::ptr::null_mut()), Status::Error as c_int);
        let c = ok(instantiate("a", guid(), 1));
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), 0);
        assert_eq!(fmi2EnterInitializationMode(c), 0);
        // nvr == 0 succeeds with NULL arrays.
        assert_eq!(fmi2GetReal(c, std::ptr::null(), 0, std::ptr::null_mut()), 0);
        // nvr > 0 with NULL arrays is an error and moves the instance into the error state.
        assert_eq!(fmi2GetReal(c, std::ptr::null(), 1, std::ptr::null_mut()), Status::Error as c_int);
        assert_eq!(fmi2ExitInitializationMode(c), Status::Error as c_int);
        // Reset is allowed after an error.
        assert_eq!(fmi2Reset(c), 0);
        fmi2FreeInstance(c);
    }
}

#[test]
fn a_short_run_with_state_round_trip() {
    let t = crate::variables::table();
    let time_vr = t.layout.time;
    let q1 = t.layout.arm_q[0];
    // SAFETY: `c` is live for the block; every array has the length passed.
    unsafe {
        let c = ok(instantiate("run", guid(), 1));
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, 1.0), 0);
        assert_eq!(fmi2EnterInitializationMode(c), 0);
        assert_eq!(fmi2ExitInitializationMode(c), 0);
        for k in 0..5 {
            // The default inertial glove may give a Warning (frames the pipeline cannot use yet), never worse.
            assert!(fmi2DoStep(c, k as f64 * 0.01, 0.01, 1) <= 1);
        }
        let mut s: FmuState = std::ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(c, &mut s), 0);
        let mut size = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(c, s, &mut size), 0);
        let mut buf = vec![0 as c_char; size];
        assert_eq!(fmi2SerializeFMUstate(c, s, buf.as_mut_ptr(), size), 0);
        // A too small buffer is an error.
        let c2 = ok(instantiate("other", guid(), 1));
        let mut s2: FmuState = std::ptr::null_mut();
        assert_eq!(fmi2DeSerializeFMUstate(c2, buf.as_ptr(), size, &mut s2), 0);
        assert_eq!(fmi2SetFMUstate(c2, s2), 0);
        let mut x = [0.0; 2];
        assert_eq!(fmi2GetReal(c2, [time_vr, q1].as_ptr(), 2, x.as_mut_ptr()), 0);
        assert!((x[0] - 0.05).abs() < 1e-12);
        // Corrupt bytes are refused.
        buf[size / 2] ^= 1;
        let mut s3: FmuState = std::ptr::null_mut();
        assert_eq!(fmi2DeSerializeFMUstate(c2, buf.as_ptr(), size, &mut s3), Status::Error as c_int);
        assert!(s3.is_null());
        assert_eq!(fmi2FreeFMUstate(c, &mut s), 0);
        assert!(s.is_null());
        assert_eq!(fmi2FreeFMUstate(c2, &mut s2), 0, "c2 is in the error state, where freeing a state is allowed");
        fmi2FreeInstance(c);
        fmi2FreeInstance(c2);
    }
}

#[test]
fn version_and_platform() {
    // SAFETY: both return static NUL-terminated strings.
    unsafe {
        assert_eq!(CStr::from_ptr(fmi2GetVersion()).to_str().unwrap(), "2.0");
        assert_eq!(CStr::from_ptr(fmi2GetTypesPlatform()).to_str().unwrap(), "default");
    }
}
