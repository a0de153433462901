//! What the bench ran on, read from /proc and /sys: the numbers mean little without it.

use serde_json::{Value, json};

pub struct Machine {
    pub cpu_model: String,
    pub cores: usize,
    pub kernel: String,
    pub kernel_version: String,
    pub preempt_rt: bool,
    pub isolated_cpus: String,
    pub governor: String,
    pub unix_time_s: u64,
}

fn read(path: &str) -> String {
    std::fs::read_to_string(path)
        .map(|s| s.trim().to_string())
        .unwrap_or_default()
}

impl Machine {
    pub fn detect() -> Self {
        let cpuinfo = read("/proc/cpuinfo");
        let cpu_model = cpuinfo
            .lines()
            .find_map(|l| l.strip_prefix("model name"))
            .and_then(|l| l.split_once(':'))
            .map(|(_, v)| v.trim().to_string())
            .unwrap_or_else(|| "unknown".into());
        let kernel_version = read("/proc/sys/kernel/version");
        let governor = read("/sys/devices/system/cpu/cpu0/cpufreq/scaling_governor");
        Self {
            cpu_model,
            cores: std::thread::available_parallelism().map_or(0, |n| n.get()),
            kernel: read("/proc/sys/kernel/osrelease"),
            preempt_rt: read("/sys/kernel/realtime") == "1"
                || kernel_version.contains("PREEMPT_RT"),
            kernel_version,
            isolated_cpus: read("/sys/devices/system/cpu/isolated"),
            governor: if governor.is_empty() {
                "none (no cpufreq)".into()
            } else {
                governor
            },
            unix_time_s: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs()),
        }
    }

    pub fn to_json(&self) -> Value {
        json!({
            "cpu_model": self.cpu_model,
            "cores": self.cores,
            "kernel": self.kernel,
            "kernel_version": self.kernel_version,
            "preempt_rt": self.preempt_rt,
            "isolated_cpus": self.isolated_cpus,
            "governor": self.governor,
            "unix_time_s": self.unix_time_s,
        })
    }

    pub fn one_line(&self) -> String {
        format!(
            "{} cores of {}, Linux {} ({}), isolated CPUs: {}, governor: {}",
            self.cores,
            self.cpu_model,
            self.kernel,
            if self.preempt_rt {
                "PREEMPT_RT"
            } else {
                "not PREEMPT_RT"
            },
            if self.isolated_cpus.is_empty() {
                "none"
            } else {
                &self.isolated_cpus
            },
            self.governor
        )
    }
}
