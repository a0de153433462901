//! cyclictest (rt-tests), the field's reference for a host's wake-up latency, run on the
//! daemon's core in the same bench, when it is installed. Run with its defaults but the
//! core, priority, period and duration, it holds /dev/cpu_dma_latency at 0 and locks its
//! memory; its latency histogram (1 us bins) becomes an HdrHistogram here.

use crate::RigError;
use hdrhistogram::Histogram;
use std::process::Command;
use steady_ipc::timing::{histogram, record};

/// The histogram's range, us: cyclictest counts what lies past it as overflows.
const HISTOGRAM_US: u32 = 20_000;

pub struct Cyclictest {
    pub wake_latency: Histogram<u64>,
    /// Wake-ups past the histogram's range (their values are lost; the max is kept).
    pub overflows: u64,
    pub command: String,
}

/// None when cyclictest is not installed.
pub fn run(
    core: usize,
    priority: i32,
    period_ns: i64,
    seconds: f64,
) -> Result<Option<Cyclictest>, RigError> {
    let args = [
        "-m".to_string(),
        format!("-p{priority}"),
        format!("-a{core}"),
        format!("-i{}", period_ns / 1000),
        format!("-D{}", seconds.ceil().max(1.0) as u64),
        "-q".into(),
        format!("-h{HISTOGRAM_US}"),
    ];
    let out = match Command::new("cyclictest").args(&args).output() {
        Ok(out) => out,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(RigError::CyclictestRun(e)),
    };
    let command = format!("cyclictest {}", args.join(" "));
    if !out.status.success() {
        return Err(RigError::CyclictestFailed {
            command,
            status: out.status,
            stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        });
    }
    let (wake_latency, overflows) = match parse(&String::from_utf8_lossy(&out.stdout)) {
        Ok(parsed) => parsed,
        Err(reason) => return Err(RigError::CyclictestOutput { command, reason }),
    };
    Ok(Some(Cyclictest {
        wake_latency,
        overflows,
        command,
    }))
}

/// cyclictest's `-h` output: `us count` rows, then `# Max Latencies:` and
/// `# Histogram Overflows:` lines.
fn parse(text: &str) -> Result<(Histogram<u64>, u64), &'static str> {
    let mut h = histogram();
    let (mut max_us, mut overflows) = (None, 0u64);
    for line in text.lines() {
        let fields: Vec<&str> = line.split_whitespace().collect();
        if let Some(rest) = line.strip_prefix("# Max Latencies:") {
            max_us = rest
                .split_whitespace()
                .next()
                .and_then(|v| v.parse::<u64>().ok());
        } else if let Some(rest) = line.strip_prefix("# Histogram Overflows:") {
            overflows = rest
                .split_whitespace()
                .next()
                .and_then(|v| v.parse().ok())
                .unwrap_or(0);
        } else if let [us, count] = fields[..]
            && let (Ok(us), Ok(count)) = (us.parse::<u64>(), count.parse::<u64>())
            && count > 0
        {
            // A bin of 1 us: its middle.
            let _ = h.record_n((us * 1000 + 500).max(1), count);
        }
    }
    let Some(max_us) = max_us else {
        return Err("no '# Max Latencies' line in its output");
    };
    // Overflows lie past the range: at least there, the largest at the max.
    if overflows > 0 {
        let _ = h.record_n(u64::from(HISTOGRAM_US) * 1000, overflows - 1);
        record(&mut h, (max_us * 1000) as i64);
    }
    Ok((h, overflows))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_bins_and_keeps_overflows_at_the_max() {
        let text = "000000 000000\n000010 000003\n000020 000001\n\
                    # Total: 000000006\n# Min Latencies: 00010\n# Avg Latencies: 00013\n\
                    # Max Latencies: 25000\n# Histogram Overflows: 00002\n";
        let (h, overflows) = parse(text).unwrap();
        assert_eq!((h.len(), overflows), (6, 2));
        assert_eq!(h.value_at_quantile(0.5) / 1000, 10);
        assert_eq!(h.max() / 1_000_000, 25);
        assert!(
            parse("000010 000003\n")
                .unwrap_err()
                .contains("Max Latencies")
        );
    }
}
