//! The clock of the software-GPU benchmarks (`render.rs` and `app/benches/viewport.rs`, through
//! `#[path]`): wall-clock time by default; with `TAGRASP_BENCH_CPU_TIME=1` the CPU time of the
//! whole process, which other work on a shared machine changes far less.

use std::time::{Duration, Instant};

/// What a benchmark's time is measured in: wall-clock time, or with `TAGRASP_BENCH_CPU_TIME=1` the
/// CPU time of the whole process (the software GPU's threads included), which other work on the
/// machine changes far less.
pub enum Clock {
    Wall(Instant),
    Cpu(Duration),
}

impl Clock {
    /// Starts the clock the environment asks for.
    pub fn start() -> Self {
        if std::env::var_os("TAGRASP_BENCH_CPU_TIME").is_some_and(|v| v == "1") {
            Self::Cpu(process_cpu_time())
        } else {
            Self::Wall(Instant::now())
        }
    }

    /// Time since [`Clock::start`].
    pub fn elapsed(&self) -> Duration {
        match self {
            Self::Wall(start) => start.elapsed(),
            Self::Cpu(start) => process_cpu_time().saturating_sub(*start),
        }
    }
}

/// User plus system time of this process so far, from `/proc/self/stat` (Linux; 100 ticks/s).
fn process_cpu_time() -> Duration {
    let stat = std::fs::read_to_string("/proc/self/stat").expect("/proc/self/stat (Linux)");
    // The fields after the parenthesised command name start at the state (field 3); utime and
    // stime are fields 14 and 15.
    let after_name = &stat[stat.rfind(')').expect("a stat line") + 2..];
    let fields: Vec<&str> = after_name.split_whitespace().collect();
    let ticks: u64 = fields[11].parse::<u64>().unwrap() + fields[12].parse::<u64>().unwrap();
    Duration::from_millis(ticks * 10)
}
