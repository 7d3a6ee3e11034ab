//! The fuzz harnesses: one function per input the core or `pidtune` reads,
//! each checking what must hold for *any* bytes, not only that nothing
//! panics (docs/FUZZING.md). `fuzz_targets/` hands them to libFuzzer;
//! `replay` runs them on stable over the corpus and its mutations.

use pid_core::{GainTable, GainTableView, Gains, OutputLimits, PidConfig, TableError};
use sim::Case;
use std::path::Path;
use supervisor_core::{
    AnyRule, Continuous, Divergence, Rule, RuleState, SupervisedPid, SupervisorConfig, Trajectory,
};
use trainer::config::TrainConfig;

/// Entries a decoded copy holds here; larger tables must be refused by
/// `decode` with `TooManyEntries` and accepted by the view.
const CAPACITY: usize = 64;

const CRC: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC);

/// `bytes` with its last four bytes replaced by the CRC of the rest, so
/// that mutations reach the checks behind the checksum.
pub fn resealed(bytes: &[u8]) -> Option<Vec<u8>> {
    let body = bytes.len().checked_sub(4)?;
    let mut sealed = bytes.to_vec();
    let crc = CRC.checksum(&sealed[..body]);
    sealed[body..].copy_from_slice(&crc.to_le_bytes());
    Some(sealed)
}

/// The gain-table reader (`GainTableView::new`, `GainTable::decode`),
/// interpolation, the supervisor a table configures, and `load_table`, on
/// the bytes and on the bytes resealed.
pub fn gain_table(data: &[u8]) {
    check_table(data);
    if let Some(sealed) = resealed(data) {
        check_table(&sealed);
    }
}

fn check_table(bytes: &[u8]) {
    let view = GainTableView::new(bytes);
    let decoded = GainTable::<CAPACITY>::decode(bytes);
    match (&view, &decoded) {
        (Ok(v), Ok(t)) => assert_eq!(v.len(), t.entries().len()),
        (Ok(v), Err(TableError::TooManyEntries { .. })) => assert!(v.len() > CAPACITY),
        (Err(a), Err(b)) => assert_eq!(a, b, "view and decode refuse differently"),
        _ => panic!("view {view:?} and decode {decoded:?} disagree"),
    }
    // The paper-only reader: the same verdict on version 1, versions 2 and
    // 3 refused (which the full reader checks further).
    match GainTableView::paper(bytes) {
        Ok(paper) => assert_eq!((Ok(paper), paper.version()), (view, 1)),
        Err(TableError::UnsupportedVersion(2 | 3)) => {}
        Err(e) => assert_eq!(view, Err(e), "the paper-only reader refuses differently"),
    }
    if let Ok(view) = view {
        accepted_table(&view, bytes);
    }
    let baseline = sim::paper_baseline();
    let Ok(pid) = PidConfig::new(sim::paper_limits(Case::Two), 1.0) else {
        unreachable!("the paper's configuration is valid")
    };
    let Ok(supervisor) = SupervisorConfig::new(baseline, 15.0, 1.0, 200) else {
        unreachable!("the paper's supervisor is valid")
    };
    let Ok(mut c) = SupervisedPid::new(&pid, &supervisor) else {
        unreachable!("the paper's baseline fits")
    };
    match c.load_table(bytes, 0.3) {
        Ok(gains) => assert!(c.pid().runs(gains)),
        Err(_) => assert!(c.pid().runs(baseline), "a refused table left other gains"),
    }
    let u = c.update(7.5, 0.0).unwrap_or_else(|fault| fault.output);
    assert!(pid.limits().contains(u));
}

fn accepted_table(view: &GainTableView<'_>, bytes: &[u8]) {
    let ranges = view.ranges();
    let mut schedules: Vec<f32> = view.entries().map(|e| e.schedule).collect();
    schedules.extend([f32::MAX, f32::MIN, 0.0, -0.0]);
    let first = schedules[0];
    schedules.extend([first + 1.0, first - 1.0, first * 0.5]);
    if let Some(&[a, b, c, d]) = bytes.first_chunk::<4>() {
        schedules.push(f32::from_le_bytes([a, b, c, d]));
    }
    for s in schedules.into_iter().filter(|s| s.is_finite()) {
        let g = view.gains_at(s).expect("a finite schedule interpolates");
        assert!(ranges.contains(&g), "gains {g:?} outside the ranges at {s}");
        Gains::new(g.kp(), g.ti(), g.td()).expect("interpolated gains pass Gains::new");
    }
    assert_eq!(view.gains_at(f32::NAN), Err(TableError::NonFiniteSchedule));
    let supervisor =
        SupervisorConfig::from_table(view).expect("a checked table builds its supervisor");
    if let Ok(pid) = PidConfig::new(view.limits(), view.sample_time())
        && let Ok(mut c) = SupervisedPid::<AnyRule>::with_rule_state(&pid, &supervisor)
    {
        let u = c.update(1.0, 0.0).unwrap_or_else(|fault| fault.output);
        assert!(pid.limits().contains(u));
    }
}

/// Little-endian `f32` words of `data`, then zeros.
fn words(data: &[u8]) -> impl Iterator<Item = f32> + '_ {
    data.chunks_exact(4)
        .map(|w| f32::from_le_bytes([w[0], w[1], w[2], w[3]]))
        .chain(std::iter::repeat(0.0))
}

/// The controller update with arbitrary `f32` configuration, gains and
/// samples, under each rule state: every output finite and within the
/// limits, faulted or not.
pub fn controller(data: &[u8]) {
    let mut w = words(data);
    let mut next = || w.next().unwrap_or(0.0);
    let (Ok(limits), dt) = (OutputLimits::new(next(), next()), next()) else {
        return;
    };
    let Ok(pid) = PidConfig::new(limits, dt) else {
        return;
    };
    let Ok(gains) = Gains::new(next(), next(), next()) else {
        return;
    };
    let Ok(paper) = SupervisorConfig::new(gains, 15.0, 1.0, 64) else {
        return;
    };
    let later = Gains::new(next(), next(), next()).ok();
    let samples: Vec<(f32, f32)> = data
        .chunks_exact(8)
        .skip(5)
        .map(|s| {
            let f = |i: usize| f32::from_le_bytes([s[i], s[i + 1], s[i + 2], s[i + 3]]);
            (f(0), f(4))
        })
        .collect();
    run::<supervisor_core::PaperOnly>(&pid, &paper, later, &samples);
    // A budget that rises evenly to λ·R_bmk, with the detector: every part
    // of `AnyRule`, faults included, which its state is not shown.
    let even = std::array::from_fn(|k| (k + 1) as f32 / 16.0);
    if let Ok(trajectory) = Trajectory::new(even)
        && let Ok(combined) = paper.with_rule(Rule::Combined(trajectory, Divergence::DEFAULT))
    {
        run::<AnyRule>(&pid, &combined, later, &samples);
    }
    if let Ok(divergence) = paper.with_rule(Rule::Divergence(Divergence::DEFAULT)) {
        run::<AnyRule>(&pid, &divergence, later, &samples);
        if let Ok(continuous) = divergence.with_forgetting(16) {
            run::<Continuous>(&pid, &continuous, later, &samples);
        }
    }
}

fn run<S: RuleState>(
    pid: &PidConfig,
    supervisor: &SupervisorConfig,
    later: Option<Gains>,
    samples: &[(f32, f32)],
) {
    let Ok(mut c) = SupervisedPid::<S>::with_rule_state(pid, supervisor) else {
        return;
    };
    for (n, &(setpoint, measurement)) in samples.iter().enumerate() {
        if n == samples.len() / 2
            && let Some(g) = later
        {
            let _ = c.start_episode(g);
        }
        let u = c
            .update(setpoint, measurement)
            .unwrap_or_else(|fault| fault.output);
        assert!(
            u.is_finite() && pid.limits().contains(u),
            "output {u} outside the limits"
        );
    }
    assert!(c.record().running_reward >= 0.0 || c.record().running_reward.is_nan());
}

/// `pidtune`'s TOML reader: the preset overlay, every key's check and the
/// loop's resolution, on any text.
pub fn loop_file(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(config) = TrainConfig::from_text(text, Path::new("fuzz.toml"), "default", Case::Two) {
        config
            .validate()
            .expect("an accepted config validates again");
    }
}

/// `pidtune identify`'s record reader: every accepted record is finite,
/// evenly spaced in strictly increasing time, with columns of one length.
pub fn record_csv(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(r) = trainer::app::identify::parse_record(text, Path::new("fuzz.csv")) {
        assert!(r.t.len() == r.u.len() && r.u.len() == r.y.len());
        assert!(r.t.iter().chain(&r.u).chain(&r.y).all(|v| v.is_finite()));
        assert!(r.t.windows(2).all(|p| p[1] > p[0]), "time must increase");
    }
}

/// The device's wire frames (docs/WIRE.md): the bytes as they arrive, and
/// as the contents of a well-formed frame (version, message, CRC made
/// good), so that mutations reach the message parser and the table checks.
/// Any bytes: the server answers only with frames the host reads, runs an
/// episode only for a request that passed every check, and leaves the
/// baseline in control; the host's reader never fails but with a reason,
/// and what it decodes encodes back to the same message.
pub fn wire(data: &[u8]) {
    serve(data);
    serve(&sealed_frame(data));
    host_reads(data);
}

/// `contents` with its CRC appended, COBS-encoded and delimited.
fn sealed_frame(contents: &[u8]) -> Vec<u8> {
    let mut raw = contents.to_vec();
    raw.extend_from_slice(&CRC.checksum(contents).to_le_bytes());
    let mut framed = vec![0; cobs::max_encoding_length(raw.len())];
    let len = cobs::encode(&raw, &mut framed);
    framed.truncate(len);
    framed.push(0);
    framed
}

/// The paper's plant, stepping as the firmware's stand-in does, counting
/// the runs it starts (episodes and relay runs).
struct StandIn {
    process: sim::StandIn<sim::DiscretePlant<2, 16>>,
    episodes: usize,
}

impl link_core::Process for StandIn {
    fn start_episode(&mut self) {
        self.process.start_episode();
        self.episodes += 1;
    }
    fn measure(&mut self) -> f32 {
        self.process.measure()
    }
    fn actuate(&mut self, output: f32) {
        self.process.actuate(output);
    }
}

fn serve(bytes: &[u8]) {
    use link_core::{EpisodeServer, FrameReader, LoopSettings, Response, Served, ServerConfig};
    let table = include_bytes!("../../tests/firmware/table.bin");
    let Ok(view) = GainTableView::new(table) else {
        unreachable!("the firmware's loop table is valid")
    };
    let (Ok(pid), Ok(supervisor)) = (
        PidConfig::new(view.limits(), view.sample_time()),
        SupervisorConfig::from_table(&view),
    ) else {
        unreachable!("the firmware's loop table configures a controller")
    };
    let Ok(mut server) = EpisodeServer::<AnyRule, 256>::new(ServerConfig {
        pid: &pid,
        supervisor: &supervisor,
        settings: LoopSettings::of_table(&view),
        // Adopting: the fuzzed frames reach the adoption's checks too.
        envelope: Some(link_core::Envelope {
            sample_time: view.sample_time(),
            limits: [-20.0, 100.0],
            setpoints: [-100.0, 100.0],
        }),
        build_id: 1,
        boot_count: 1,
        idle_setpoint: 0.0,
        paced: false,
    }) else {
        unreachable!("the firmware's loop fits the server")
    };
    let Some(plant) = sim::PlantModel::paper()
        .discretize(1.0)
        .ok()
        .and_then(|model| model.plant().ok())
    else {
        unreachable!("the paper's plant discretises")
    };
    let mut process = StandIn {
        process: sim::StandIn(plant),
        episodes: 0,
    };
    let mut sent = Vec::new();
    let mut ran = 0;
    for &byte in bytes {
        let before = process.episodes;
        match server.receive(byte, &mut process, &mut sent) {
            Ok(Some(
                Served::Episode { cached: false, .. } | Served::Experiment { cached: false, .. },
            )) => {
                assert_eq!(process.episodes, before + 1);
                ran += 1;
            }
            Ok(_) => assert_eq!(process.episodes, before, "only a passed request runs"),
            Err(never) => match never {},
        }
    }
    assert_eq!(process.episodes, ran);
    let mut reader = FrameReader::<{ link_core::MAX_FRAME }>::default();
    for &byte in &sent {
        if let Some(frame) = reader.push(byte) {
            let frame = frame.expect("the server's frames fit");
            assert!(
                link_core::decode::<Response>(frame).is_ok(),
                "the server sent a frame the host cannot read"
            );
        }
    }
    // The baseline is in control: the idle sample is a fresh baseline
    // controller's.
    let Ok(mut reference) = SupervisedPid::<AnyRule>::with_rule_state(&pid, &supervisor) else {
        unreachable!("the baseline fits")
    };
    reference.set_supervision(false);
    let mut probe = Probe(1.25, 0.0);
    server.idle_sample(&mut probe);
    let expected = reference.update(0.0, 1.25).unwrap_or_else(|f| f.output);
    assert_eq!(
        probe.1.to_bits(),
        expected.to_bits(),
        "the baseline is in control"
    );
}

struct Probe(f32, f32);

impl link_core::Process for Probe {
    fn start_episode(&mut self) {
        panic!("an idle sample starts no episode");
    }
    fn measure(&mut self) -> f32 {
        self.0
    }
    fn actuate(&mut self, output: f32) {
        self.1 = output;
    }
}

fn host_reads(bytes: &[u8]) {
    use link_core::{FrameReader, MAX_FRAME, Response, decode, encode};
    let mut reader = FrameReader::<MAX_FRAME>::default();
    for &byte in bytes {
        if let Some(Ok(frame)) = reader.push(byte)
            && let Ok(response) = decode::<Response>(frame)
        {
            let mut wire = [0u8; MAX_FRAME + 1];
            let len = encode(&response, &mut wire).expect("a decoded response encodes");
            let again = decode::<Response>(&mut wire[..len - 1]).expect("and decodes");
            assert_eq!(again, response);
        }
    }
}

/// A harness: checks what must hold for one input.
pub type Harness = fn(&[u8]);

/// The harnesses by name.
pub const TARGETS: [(&str, Harness); 5] = [
    ("gain_table", gain_table),
    ("controller", controller),
    ("loop_file", loop_file),
    ("record_csv", record_csv),
    ("wire", wire),
];
