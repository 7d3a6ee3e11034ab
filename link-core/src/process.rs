//! The plant side of the device: what the episode server drives.

/// The process under control, one sample at a time. The server calls
/// [`Process::measure`] and then [`Process::actuate`] once per sample; a
/// board paces them (e.g. `measure` waits for the sample timer), a
/// stand-in model simply steps.
pub trait Process {
    /// Brings the process to an episode's start condition, before every
    /// episode and every relay run: the stand-in model resets to rest; a
    /// real process might wait until the baseline has settled it.
    fn start_episode(&mut self);

    /// The measurement `y_n` of this sample.
    fn measure(&mut self) -> f32;

    /// Applies the controller output `u_n` until the next sample.
    fn actuate(&mut self, output: f32);
}
