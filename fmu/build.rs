//! Link arguments of the FMU binary.

fn main() {
    // fmpy and other importers dlclose the library in fmi2FreeInstance. Rust's standard library may register
    // thread-local destructors on the calling thread (for example while formatting a panic message); if the
    // library were unmapped before that thread exits, the process would crash. `-z nodelete` keeps it mapped.
    // See: https://github.com/rust-lang/rust/issues/59629
    println!("cargo:rustc-cdylib-link-arg=-Wl,-z,nodelete");
}
