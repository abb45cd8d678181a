//! Makes the binary find libtorch at run time without LD_LIBRARY_PATH (rpath), and links
//! libtorch_cuda when the full CUDA wheel is installed (the linker's --as-needed would
//! otherwise drop it, since no symbol of it is referenced directly).
use std::path::Path;

fn main() {
    println!("cargo:rerun-if-env-changed=DEP_TCH_LIBTORCH_LIB");
    println!("cargo:rerun-if-env-changed=REGSEG_LINK_CUDA");
    let Ok(lib_dir) = std::env::var("DEP_TCH_LIBTORCH_LIB") else {
        return;
    };
    println!("cargo:rustc-link-arg=-Wl,-rpath,{lib_dir}");
    let lib = Path::new(&lib_dir);
    // The full wheel ships the NVIDIA libraries beside `torch/` (site-packages/nvidia/...);
    // the CPU-only install leaves them out, and then libtorch_cuda could not load.
    let full_wheel = lib
        .parent()
        .and_then(Path::parent)
        .map(|site| site.join("nvidia").join("cudnn").is_dir())
        .unwrap_or(false);
    let forced = std::env::var("REGSEG_LINK_CUDA").is_ok_and(|v| v == "1");
    if lib.join("libtorch_cuda.so").is_file() && (full_wheel || forced) {
        println!("cargo:rustc-link-arg=-Wl,--no-as-needed,-ltorch_cuda,--as-needed");
    }
}
