//! The flags that raise the limits of [`gastric_mill::limits::Limits`],
//! shared by every command that runs simulations.

use gastric_mill::limits::Limits;

/// Limits on the work a command may start (defaults: docs/guarantees.md).
#[derive(clap::Args, Debug, Clone)]
pub struct LimitArgs {
    /// Longest simulated time of one run, s.
    #[arg(long, default_value_t = Limits::default().max_duration)]
    max_duration: f64,
    /// Most integration steps of one run.
    #[arg(long, default_value_t = Limits::default().max_steps)]
    max_steps: u64,
    /// Most bytes of output (trajectory or results) one command may write.
    #[arg(long, default_value_t = Limits::default().max_output_bytes)]
    max_output: u64,
    /// Most spikes in one motor input.
    #[arg(long, default_value_t = Limits::default().max_spikes)]
    max_spikes: u64,
    /// Most runs in one sweep.
    #[arg(long, default_value_t = Limits::default().max_runs)]
    max_runs: u64,
    /// Highest stimulation frequency of an isometric rig, Hz.
    #[arg(long, default_value_t = Limits::default().max_stimulus_hz)]
    max_stimulus_hz: f64,
    /// Largest muscle strength f_max of an isometric rig, mN.
    #[arg(long, default_value_t = Limits::default().max_force_mn)]
    max_force: f64,
}

impl LimitArgs {
    /// The limits these flags set.
    pub fn limits(&self) -> Limits {
        Limits {
            max_duration: self.max_duration,
            max_steps: self.max_steps,
            max_output_bytes: self.max_output,
            max_spikes: self.max_spikes,
            max_runs: self.max_runs,
            max_stimulus_hz: self.max_stimulus_hz,
            max_force_mn: self.max_force,
            names: gastric_mill::limits::Names::Flags,
        }
    }
}
