//! Which device models run on: CUDA when libtorch sees a GPU, else CPU; overridable.

use tch::Device;

/// `REGSEG_DEVICE=cpu|cuda|cuda:N` overrides; otherwise CUDA if available.
pub fn choose() -> Result<Device, String> {
    match std::env::var("REGSEG_DEVICE").ok().as_deref() {
        None | Some("") | Some("auto") => Ok(Device::cuda_if_available()),
        Some("cpu") => Ok(Device::Cpu),
        Some(s) => {
            let index = match s {
                "cuda" => 0,
                _ => s
                    .strip_prefix("cuda:")
                    .and_then(|n| n.parse::<usize>().ok())
                    .ok_or_else(|| {
                        format!("REGSEG_DEVICE={s:?}: expected cpu, cuda, cuda:N or auto")
                    })?,
            };
            let count = tch::Cuda::device_count();
            if (index as i64) < count {
                Ok(Device::Cuda(index))
            } else {
                Err(format!(
                    "REGSEG_DEVICE={s}: libtorch sees {count} CUDA device(s)"
                ))
            }
        }
    }
}

/// One line for `regseg --version`-style reports: libtorch build and what it can use.
pub fn describe() -> String {
    let cuda = if tch::Cuda::is_available() {
        format!("CUDA available ({} device(s))", tch::Cuda::device_count())
    } else {
        "CUDA not available".to_string()
    };
    let build = if tch::utils::has_cuda() {
        "with CUDA"
    } else {
        "CPU only"
    };
    format!(
        "libtorch ({build} build) · {cuda} · {} CPU threads",
        tch::get_num_threads()
    )
}

/// Sets libtorch's and rayon's thread counts.
pub fn set_threads(threads: Option<usize>) {
    if let Some(n) = threads.filter(|&n| n > 0) {
        tch::set_num_threads(n as i32);
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global();
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn libtorch_loads_and_computes() {
        let t = tch::Tensor::from_slice(&[1.0f32, 2.0, 3.0]);
        let sum = (&t * 2.0).sum(tch::Kind::Float).double_value(&[]);
        assert_eq!(sum, 12.0);
        assert!(super::describe().starts_with("libtorch"));
    }
}
