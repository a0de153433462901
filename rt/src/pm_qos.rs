//! Power-management latency: while a loop runs, it asks the kernel (PM QoS,
//! /dev/cpu_dma_latency) to keep every core out of idle states slower to leave than the
//! given bound. Deep C-states (on a VM, the host halting the vCPU) add tens to hundreds
//! of microseconds to every wake-up; cyclictest holds 0 for the same reason.

use std::io::Write;
use std::path::Path;

/// The kernel's PM QoS request file.
pub const CPU_DMA_LATENCY: &str = "/dev/cpu_dma_latency";

/// The largest bound accepted, us: a second is already no bound at all.
pub const MAX_LATENCY_US: u32 = 1_000_000;

#[derive(Debug, thiserror::Error)]
pub enum PmQosError {
    #[error("cpu_dma_latency_us = {0} is out of range: 0 to {MAX_LATENCY_US}")]
    OutOfRange(u32),
    #[error("cannot open {path} ({source}); idle states stay as the kernel chooses")]
    Open {
        path: String,
        source: std::io::Error,
    },
    #[error("cannot write {path} ({source}); idle states stay as the kernel chooses")]
    Write {
        path: String,
        source: std::io::Error,
    },
}

/// A held request: the kernel keeps it exactly as long as the file stays open, so
/// dropping this (or the process dying) releases it.
#[derive(Debug)]
pub struct PmQosGuard {
    _file: std::fs::File,
    pub latency_us: u32,
}

/// Holds `latency_us` on /dev/cpu_dma_latency until the guard is dropped.
pub fn hold_cpu_dma_latency(latency_us: u32) -> Result<PmQosGuard, PmQosError> {
    hold_at(Path::new(CPU_DMA_LATENCY), latency_us)
}

/// As [`hold_cpu_dma_latency`] on another file (tests use a plain file).
pub fn hold_at(path: &Path, latency_us: u32) -> Result<PmQosGuard, PmQosError> {
    if latency_us > MAX_LATENCY_US {
        return Err(PmQosError::OutOfRange(latency_us));
    }
    let shown = path.display().to_string();
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(|source| PmQosError::Open {
            path: shown.clone(),
            source,
        })?;
    // The kernel takes the request as a native-endian s32 (or as text); binary is exact.
    file.write_all(&(latency_us as i32).to_ne_bytes())
        .map_err(|source| PmQosError::Write {
            path: shown,
            source,
        })?;
    Ok(PmQosGuard {
        _file: file,
        latency_us,
    })
}

/// The bound in force now, us (the smallest request any process holds), if readable.
pub fn current_cpu_dma_latency_us() -> Option<u32> {
    let bytes = std::fs::read(CPU_DMA_LATENCY).ok()?;
    let raw: [u8; 4] = bytes.get(..4)?.try_into().ok()?;
    u32::try_from(i32::from_ne_bytes(raw)).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_the_bound_as_a_native_s32_and_refuses_out_of_range() {
        let dir = std::env::temp_dir().join(format!("steady-rt-pmqos-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("cpu_dma_latency");
        std::fs::write(&file, []).unwrap();
        let guard = hold_at(&file, 0).unwrap();
        assert_eq!(guard.latency_us, 0);
        assert_eq!(std::fs::read(&file).unwrap(), 0i32.to_ne_bytes());
        drop(guard);
        assert!(matches!(
            hold_at(&file, MAX_LATENCY_US + 1),
            Err(PmQosError::OutOfRange(_))
        ));
        let missing = hold_at(&dir.join("absent"), 0).unwrap_err().to_string();
        assert!(
            missing.contains("cannot open") && missing.contains("absent"),
            "{missing}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
