//! The episode server on the host build: an episode over the link is the
//! simulator's episode bit for bit; repeats come from the cache; every kind
//! of malformed frame is refused with its reason and leaves the baseline in
//! control.

use link_core::{
    Adopt, AdoptAt, Adoption, Envelope, EpisodeDone, EpisodeServer, FrameReader, LoopSettings,
    MAX_FRAME, OperatingPoint, PROTOCOL_VERSION, Process, Reason, Request, Response, RunEpisode,
    SampleChunk, Served, ServerConfig, Unadmitted, decode, decode_versioned, encode, encode_as,
};
use pid_core::{
    GainTable, GainTableView, Gains, OutputLimits, ParamRanges, PidConfig, RuleKind, RuleSettings,
    SupervisorSettings, TableEntry,
};
use proptest::prelude::*;
use sim::{DiscretePlant, PlantModel, StepTest, run_step_test};
use supervisor_core::{
    AnyRule, EpisodeRecord, PaperOnly, RuleState, SupervisedPid, SupervisorConfig,
};

const LEN: u32 = 200;

fn baseline() -> Gains {
    Gains::new(4.56, 8.85, 5.90).unwrap()
}

fn pid() -> &'static PidConfig {
    Box::leak(Box::new(
        PidConfig::new(OutputLimits::new(-20.0, 100.0).unwrap(), 1.0).unwrap(),
    ))
}

fn supervisor() -> &'static SupervisorConfig {
    Box::leak(Box::new(
        SupervisorConfig::new(baseline(), 15.0, 1.0, LEN).unwrap(),
    ))
}

fn settings_table(entries: &[TableEntry], rule: RuleSettings) -> Vec<u8> {
    let table = GainTable::<4>::new(
        1.0,
        OutputLimits::new(-20.0, 100.0).unwrap(),
        ParamRanges::PAPER,
        baseline(),
        SupervisorSettings {
            benchmark_mse: 15.0,
            lambda: 1.0,
            episode_len: LEN,
        },
        entries,
    )
    .unwrap()
    .with_rule(rule)
    .unwrap();
    let mut bytes = vec![0; table.encoded_len()];
    table.encode(&mut bytes).unwrap();
    bytes
}

fn table(gains: Gains) -> Vec<u8> {
    settings_table(
        &[TableEntry {
            schedule: 0.3,
            gains,
        }],
        RuleSettings::PAPER,
    )
}

fn settings() -> LoopSettings {
    LoopSettings::of_table(&GainTableView::new(&table(baseline())).unwrap())
}

/// The paper's plant, as the firmware's stand-in process steps it,
/// counting the episodes it starts.
struct StandIn {
    process: sim::StandIn<DiscretePlant<2, 16>>,
    starts: usize,
    /// What it reports and takes at rest: a device in absolute units.
    rest: OperatingPoint,
}

impl StandIn {
    fn new() -> Self {
        Self {
            process: sim::StandIn(paper_plant()),
            starts: 0,
            rest: OperatingPoint::ZERO,
        }
    }
}

fn paper_plant() -> DiscretePlant<2, 16> {
    PlantModel::paper()
        .discretize(1.0)
        .unwrap()
        .plant()
        .unwrap()
}

impl Process for StandIn {
    fn start_episode(&mut self) {
        self.process.start_episode();
        self.starts += 1;
    }
    fn measure(&mut self) -> f32 {
        self.process.measure() + self.rest.y
    }
    fn actuate(&mut self, output: f32) {
        self.process.actuate(output - self.rest.u);
    }
}

fn server<S: RuleState>() -> EpisodeServer<'static, S, 256> {
    EpisodeServer::new(ServerConfig {
        pid: pid(),
        supervisor: supervisor(),
        settings: settings(),
        envelope: None,
        build_id: 0xB0_1D,
        boot_count: 3,
        idle_setpoint: 0.0,
        paced: false,
    })
    .unwrap()
}

fn frame(request: &Request<'_>) -> Vec<u8> {
    let mut wire = [0u8; MAX_FRAME + 1];
    let len = encode(request, &mut wire).unwrap();
    wire[..len].to_vec()
}

fn run(id: u32, table: &[u8]) -> Vec<u8> {
    frame(&Request::RunEpisode(RunEpisode {
        id,
        setpoint: 7.5,
        supervised: true,
        bumpless_switch: false,
        table,
    }))
}

/// Feeds `bytes`; returns what was served and every response sent.
fn feed<S: RuleState>(
    server: &mut EpisodeServer<'_, S, 256>,
    process: &mut StandIn,
    bytes: &[u8],
) -> (Vec<Served>, Vec<Response>) {
    let mut sent = Vec::new();
    let served = bytes
        .iter()
        .filter_map(|&b| server.receive(b, process, &mut sent).unwrap())
        .collect();
    let mut reader = FrameReader::<MAX_FRAME>::default();
    let mut responses = Vec::new();
    for &b in &sent {
        if let Some(frame) = reader.push(b) {
            responses.push(decode::<Response>(frame.unwrap()).unwrap());
        }
    }
    (served, responses)
}

fn episode_of(responses: &[Response]) -> (Vec<f32>, Vec<f32>, EpisodeDone) {
    let (mut y, mut u) = (Vec::new(), Vec::new());
    let mut done = None;
    for r in responses {
        match r {
            Response::Samples(SampleChunk {
                first,
                y: cy,
                u: cu,
                ..
            }) => {
                assert_eq!(*first as usize, y.len());
                y.extend_from_slice(cy);
                u.extend_from_slice(cu);
            }
            Response::Done(d) => done = Some(*d),
            other => panic!("unexpected {other:?}"),
        }
    }
    (y, u, done.expect("a Done frame"))
}

fn simulated(gains: Gains) -> (Vec<f32>, Vec<f32>, supervisor_core::EpisodeRecord) {
    episode_with(pid(), supervisor(), gains, LEN)
}

/// The simulator's step test of `samples` on the paper's plant under
/// `pid` and `supervisor`, starting with `gains`.
fn episode_with(
    pid: &PidConfig,
    supervisor: &SupervisorConfig,
    gains: Gains,
    samples: u32,
) -> (Vec<f32>, Vec<f32>, supervisor_core::EpisodeRecord) {
    episode_with_load(pid, supervisor, gains, samples, None)
}

/// [`episode_with`] with a load step at the plant input.
fn episode_with_load(
    pid: &PidConfig,
    supervisor: &SupervisorConfig,
    gains: Gains,
    samples: u32,
    load: Option<sim::LoadDisturbance>,
) -> (Vec<f32>, Vec<f32>, supervisor_core::EpisodeRecord) {
    let mut c = SupervisedPid::<AnyRule>::with_rule_state(pid, supervisor).unwrap();
    c.start_episode(gains).unwrap();
    let (mut y, mut u) = (Vec::new(), Vec::new());
    let record = run_step_test(
        &mut paper_plant(),
        &mut c,
        StepTest {
            setpoint: 7.5,
            samples,
        },
        load,
        || 0.0,
        |_, yn, un| {
            y.push(yn);
            u.push(un);
        },
    );
    (y, u, record)
}

#[test]
fn an_episode_over_the_link_is_the_simulators_bit_for_bit() {
    for gains in [baseline(), Gains::new(9.5, 2.0, 0.5).unwrap()] {
        let mut server = server::<PaperOnly>();
        let mut process = StandIn::new();
        let (served, responses) = feed(&mut server, &mut process, &run(41, &table(gains)));
        assert_eq!(
            served,
            [Served::Episode {
                id: 41,
                cached: false
            }]
        );
        let (y, u, done) = episode_of(&responses);
        let (sy, su, record) = simulated(gains);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&y), bits(&sy));
        assert_eq!(bits(&u), bits(&su));
        assert_eq!(done.record, record);
        assert_eq!(done.explored, [gains.kp(), gains.ti(), gains.td()]);
        assert!(!done.cached);
    }
    // The second gain set is the one the supervisor switches.
    assert!(
        simulated(Gains::new(9.5, 2.0, 0.5).unwrap())
            .2
            .switched_at
            .is_some()
    );
}

#[test]
fn a_repeated_request_is_answered_from_the_cache_and_a_new_one_runs() {
    let mut server = server::<PaperOnly>();
    let mut process = StandIn::new();
    let request = run(5, &table(baseline()));
    let (_, first) = feed(&mut server, &mut process, &request);
    let (served, again) = feed(&mut server, &mut process, &request);
    assert_eq!(
        served,
        [Served::Episode {
            id: 5,
            cached: true
        }]
    );
    assert_eq!(process.starts, 1, "the plant ran once");
    let (y, u, done) = episode_of(&again);
    let (y0, u0, done0) = episode_of(&first);
    assert_eq!((y, u), (y0, u0));
    assert!(done.cached);
    assert_eq!(done.record, done0.record);
    // A refused request leaves the cache: the repeat still comes from it.
    let mut broken = table(baseline());
    broken[20] ^= 1;
    let (served, _) = feed(&mut server, &mut process, &run(6, &broken));
    assert!(matches!(served[..], [Served::Refused(_)]));
    let (served, _) = feed(&mut server, &mut process, &request);
    assert_eq!(
        served,
        [Served::Episode {
            id: 5,
            cached: true
        }]
    );
    assert_eq!(process.starts, 1);
    // The same id with other gains is another request.
    let other = run(5, &table(Gains::new(3.0, 9.0, 4.0).unwrap()));
    let (served, _) = feed(&mut server, &mut process, &other);
    assert_eq!(
        served,
        [Served::Episode {
            id: 5,
            cached: false
        }]
    );
    assert_eq!(process.starts, 2);
}

#[test]
fn a_hello_reports_the_loop_and_the_build() {
    let mut server = server::<PaperOnly>();
    let (served, responses) = feed(&mut server, &mut StandIn::new(), &frame(&Request::Hello));
    assert_eq!(served, [Served::Hello]);
    match &responses[..] {
        [Response::Hello(h)] => {
            assert_eq!(h.protocol, PROTOCOL_VERSION);
            assert_eq!((h.build_id, h.boot_count, h.max_samples), (0xB0_1D, 3, 256));
            assert!(h.settings.same_as(&settings()));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_host_of_version_1_is_answered_in_version_1() {
    // Every response to a version 1 request is a version 1 frame, and the
    // hello says 1: a host of version 1 runs its episodes as before.
    let mut server = server::<PaperOnly>();
    let mut process = StandIn::new();
    for (version, expected) in [(1, 1), (2, 2), (3, 3)] {
        let mut wire = [0u8; MAX_FRAME + 1];
        let hello_len = encode_as(version, &Request::Hello, &mut wire).unwrap();
        let mut bytes = wire[..hello_len].to_vec();
        let episode = Request::RunEpisode(RunEpisode {
            id: version.into(),
            setpoint: 7.5,
            supervised: true,
            bumpless_switch: false,
            table: &table(baseline()),
        });
        let len = encode_as(version, &episode, &mut wire).unwrap();
        bytes.extend(&wire[..len]);
        let mut sent = Vec::new();
        for &b in &bytes {
            server.receive(b, &mut process, &mut sent).unwrap();
        }
        let mut reader = FrameReader::<MAX_FRAME>::default();
        let mut frames = 0;
        for &b in &sent {
            if let Some(frame) = reader.push(b) {
                let (v, response) = decode_versioned::<Response>(frame.unwrap()).unwrap();
                assert_eq!(v, expected);
                if let Response::Hello(h) = response {
                    assert_eq!(h.protocol, expected);
                }
                frames += 1;
            }
        }
        // The hello, 200 samples in chunks of 32, the end.
        assert_eq!(frames, 1 + 7 + 1);
    }
    // A version the server does not speak is refused in version 1.
    let mut wire = [0u8; MAX_FRAME + 1];
    let len = encode_as(PROTOCOL_VERSION + 1, &Request::Hello, &mut wire).unwrap();
    let mut sent = Vec::new();
    for &b in &wire[..len] {
        server.receive(b, &mut process, &mut sent).unwrap();
    }
    let mut reader = FrameReader::<MAX_FRAME>::default();
    let mut refusal = None;
    for &b in &sent {
        if let Some(f) = reader.push(b) {
            refusal = Some(decode_versioned::<Response>(f.unwrap()).unwrap());
            break;
        }
    }
    match refusal {
        Some((1, Response::Refused(r))) => assert_eq!(r.reason, Reason::Version),
        other => panic!("{other:?}"),
    }
}

/// The frame's COBS bytes re-encoded after `edit` changed its raw contents.
fn edited(frame: &[u8], edit: impl FnOnce(&mut Vec<u8>)) -> Vec<u8> {
    let mut raw = frame[..frame.len() - 1].to_vec();
    let len = cobs::decode_in_place(&mut raw).unwrap();
    raw.truncate(len);
    edit(&mut raw);
    let mut out = vec![0; cobs::max_encoding_length(raw.len())];
    let n = cobs::encode(&raw, &mut out);
    out.truncate(n);
    out.push(0);
    out
}

fn crc(bytes: &[u8]) -> [u8; 4] {
    crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC)
        .checksum(bytes)
        .to_le_bytes()
}

fn refused_with<S: RuleState>(bytes: &[u8]) -> Reason {
    let mut server = server::<S>();
    let mut process = StandIn::new();
    let (served, responses) = feed(&mut server, &mut process, bytes);
    assert_eq!(process.starts, 0, "no episode ran");
    let [Served::Refused(refusal)] = served[..] else {
        panic!("{served:?}");
    };
    assert_eq!(responses, [Response::Refused(refusal)]);
    // The baseline is still in control: the server's idle sample is the
    // baseline controller's, from rest, bit for bit.
    let mut reference = SupervisedPid::new(pid(), supervisor()).unwrap();
    reference.set_supervision(false);
    let mut probe = Probe::default();
    for y in [0.0, 1.5, -2.0, 3.25] {
        probe.y = y;
        server.idle_sample(&mut probe);
        assert_eq!(
            probe.u.to_bits(),
            reference.update(0.0, y).unwrap().to_bits()
        );
    }
    refusal.reason
}

#[derive(Default)]
struct Probe {
    y: f32,
    u: f32,
}

impl Process for Probe {
    fn start_episode(&mut self) {
        panic!("no episode runs while idle");
    }
    fn measure(&mut self) -> f32 {
        self.y
    }
    fn actuate(&mut self, output: f32) {
        self.u = output;
    }
}

#[test]
fn every_kind_of_malformed_frame_is_refused_and_the_baseline_stays() {
    let good = run(9, &table(baseline()));
    let bad_checksum = edited(&good, |raw| *raw.last_mut().unwrap() ^= 0x40);
    assert_eq!(refused_with::<PaperOnly>(&bad_checksum), Reason::Checksum);
    let wrong_version = edited(&good, |raw| {
        raw[0] = PROTOCOL_VERSION + 1;
        let n = raw.len() - 4;
        let c = crc(&raw[..n]);
        raw[n..].copy_from_slice(&c);
    });
    assert_eq!(refused_with::<PaperOnly>(&wrong_version), Reason::Version);
    let truncated = [&good[..good.len() / 2], &[0]].concat();
    assert!(matches!(
        refused_with::<PaperOnly>(&truncated),
        Reason::Framing | Reason::Checksum
    ));
    let trailing = edited(&good, |raw| {
        let n = raw.len() - 4;
        raw.truncate(n);
        raw.push(0x55);
        let c = crc(raw);
        raw.extend_from_slice(&c);
    });
    assert_eq!(refused_with::<PaperOnly>(&trailing), Reason::Malformed);
    let oversized = [vec![0x11; MAX_FRAME + 1], vec![0]].concat();
    assert_eq!(refused_with::<PaperOnly>(&oversized), Reason::Oversized);
    let not_cobs = [0x05, 0x01, 0x00];
    assert_eq!(refused_with::<PaperOnly>(&not_cobs), Reason::Framing);

    let mut broken_table = table(baseline());
    broken_table[20] ^= 1;
    assert_eq!(
        refused_with::<PaperOnly>(&run(9, &broken_table)),
        Reason::Table
    );
    let other_loop = {
        let mut t = GainTable::<1>::decode(&table(baseline())).unwrap();
        t = GainTable::new(
            1.0,
            OutputLimits::new(0.0, 100.0).unwrap(),
            t.ranges(),
            baseline(),
            t.supervisor(),
            t.entries(),
        )
        .unwrap();
        let mut bytes = vec![0; t.encoded_len()];
        t.encode(&mut bytes).unwrap();
        bytes
    };
    assert_eq!(
        refused_with::<PaperOnly>(&run(9, &other_loop)),
        Reason::Settings
    );
    let two_entries = settings_table(
        &[
            TableEntry {
                schedule: 0.1,
                gains: baseline(),
            },
            TableEntry {
                schedule: 0.5,
                gains: baseline(),
            },
        ],
        RuleSettings::PAPER,
    );
    assert_eq!(
        refused_with::<PaperOnly>(&run(9, &two_entries)),
        Reason::NotOneEntry
    );
    let divergence = settings_table(
        &[TableEntry {
            schedule: 0.3,
            gains: baseline(),
        }],
        RuleSettings {
            kind: RuleKind::Divergence,
            ..RuleSettings::PAPER
        },
    );
    assert_eq!(
        refused_with::<PaperOnly>(&run(9, &divergence)),
        Reason::Rule
    );
    let nan_setpoint = frame(&Request::RunEpisode(RunEpisode {
        id: 9,
        setpoint: f32::NAN,
        supervised: true,
        bumpless_switch: false,
        table: &table(baseline()),
    }));
    assert_eq!(refused_with::<PaperOnly>(&nan_setpoint), Reason::Setpoint);
}

#[test]
fn an_image_with_every_rule_runs_a_divergence_table() {
    let divergence = settings_table(
        &[TableEntry {
            schedule: 0.3,
            gains: baseline(),
        }],
        RuleSettings {
            kind: RuleKind::Divergence,
            ..RuleSettings::PAPER
        },
    );
    let mut server = server::<AnyRule>();
    let (served, _) = feed(&mut server, &mut StandIn::new(), &run(1, &divergence));
    assert_eq!(
        served,
        [Served::Episode {
            id: 1,
            cached: false
        }]
    );
}

#[test]
fn the_largest_frames_fit() {
    let full = |x: f32| heapless::Vec::from_slice(&[x; link_core::CHUNK_SAMPLES]).unwrap();
    let largest = [
        Response::Samples(SampleChunk {
            id: u32::MAX,
            first: u32::MAX,
            y: full(f32::MAX),
            u: full(-f32::MAX),
        }),
        Response::Done(EpisodeDone {
            id: u32::MAX,
            cached: true,
            explored: [f32::MAX; 3],
            record: EpisodeRecord {
                switched_at: Some(u32::MAX),
                reward_at_switch: Some(f32::MAX),
                running_reward: f32::MAX,
                samples: u32::MAX,
                faults: u16::MAX,
                failed: true,
            },
        }),
    ];
    let mut wire = [0u8; MAX_FRAME + 1];
    let samples = encode(&largest[0], &mut wire).unwrap();
    assert_eq!(samples - 1, 276, "docs/WIRE.md gives this size");
    for message in &largest {
        let len = encode(message, &mut wire).unwrap();
        assert!(len <= MAX_FRAME + 1);
        assert_eq!(decode::<Response>(&mut wire[..len - 1]).unwrap(), *message);
    }
    let v2 = settings_table(
        &[TableEntry {
            schedule: 0.3,
            gains: baseline(),
        }],
        RuleSettings {
            kind: RuleKind::Combined,
            ..RuleSettings::PAPER
        },
    );
    assert!(
        frame(&Request::RunEpisode(RunEpisode {
            id: u32::MAX,
            setpoint: f32::MAX,
            supervised: true,
            bumpless_switch: true,
            table: &v2,
        }))
        .len()
            <= MAX_FRAME + 1
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Any bytes: no panic, every answer a frame the host can read, and a
    /// good request after the garbage still runs.
    #[test]
    fn garbage_never_breaks_the_server(noise in proptest::collection::vec(any::<u8>(), 0..600)) {
        let mut server = server::<AnyRule>();
        let mut process = StandIn::new();
        let (_, responses) = feed(&mut server, &mut process, &noise);
        for r in &responses {
            prop_assert!(!matches!(r, Response::Samples(_)) || process.starts > 0);
        }
        let (served, _) = feed(&mut server, &mut process, &[&[0u8][..], &run(77, &table(baseline()))].concat());
        let ran = Served::Episode { id: 77, cached: false };
        prop_assert!(served.contains(&ran));
    }
}

// A host's loop, adopted inside the device's envelope (protocol 3).

/// The board's envelope: the plant's `Δt`, its actuator's range, setpoints
/// within ±50.
const ENVELOPE: Envelope = Envelope {
    sample_time: 1.0,
    limits: [-20.0, 100.0],
    setpoints: [-50.0, 50.0],
};

/// A server of the paper's loop that adopts loops inside [`ENVELOPE`],
/// its controller's fault output `fault`.
fn adopting(fault: Option<f32>) -> EpisodeServer<'static, AnyRule, 256> {
    let pid: &'static PidConfig = Box::leak(Box::new(pid().with_fault_output(fault).unwrap()));
    EpisodeServer::new(ServerConfig {
        pid,
        supervisor: supervisor(),
        settings: settings(),
        envelope: Some(ENVELOPE),
        build_id: 0xB0_1D,
        boot_count: 3,
        idle_setpoint: 0.0,
        paced: false,
    })
    .unwrap()
}

/// Another loop on the same plant: its own limits, baseline, `R_bmk`, `T`
/// and `Δt`, with `gains` as its one entry.
fn other_loop(gains: Gains, limits: [f32; 2], sample_time: f32, len: u32) -> Vec<u8> {
    let table = GainTable::<1>::new(
        sample_time,
        OutputLimits::new(limits[0], limits[1]).unwrap(),
        ParamRanges::PAPER,
        Gains::new(2.0, 12.0, 1.0).unwrap(),
        SupervisorSettings {
            benchmark_mse: 22.0,
            lambda: 1.0,
            episode_len: len,
        },
        &[TableEntry {
            schedule: 0.3,
            gains,
        }],
    )
    .unwrap();
    let mut bytes = vec![0; table.encoded_len()];
    table.encode(&mut bytes).unwrap();
    bytes
}

/// The simulator's episode of `table`'s loop (its limits, supervisor and
/// `T` = `samples`) with `gains`, on the paper's plant in deviations: what a
/// device that adopted it must run.
fn simulated_loop(
    table: &[u8],
    gains: Gains,
    samples: u32,
) -> (Vec<f32>, Vec<f32>, supervisor_core::EpisodeRecord) {
    let view = GainTableView::new(table).unwrap();
    let pid = PidConfig::new(view.limits(), 1.0).unwrap();
    let supervisor = SupervisorConfig::from_table(&view).unwrap();
    episode_with(&pid, &supervisor, gains, samples)
}

fn adopt(table: &[u8]) -> Vec<u8> {
    frame(&Request::Adopt(Adopt { table }))
}

fn adopt_at(table: &[u8], rest: OperatingPoint) -> Vec<u8> {
    frame(&Request::AdoptAt(AdoptAt { table, rest }))
}

fn hello_settings<S: RuleState>(server: &mut EpisodeServer<'_, S, 256>) -> LoopSettings {
    match &feed(server, &mut StandIn::new(), &frame(&Request::Hello)).1[..] {
        [Response::Hello(h)] => h.settings,
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_loop_inside_the_envelope_is_adopted_and_runs_as_the_simulator_runs_it() {
    let mut server = adopting(None);
    let mut process = StandIn::new();
    let gains = Gains::new(3.0, 9.0, 2.0).unwrap();
    let other = other_loop(gains, [-10.0, 20.0], 1.0, 150);
    let other_settings = LoopSettings::of_table(&GainTableView::new(&other).unwrap());
    let (served, responses) = feed(&mut server, &mut process, &adopt(&other));
    assert_eq!(served, [Served::Adoption { adopted: true }]);
    assert_eq!(
        responses,
        [Response::Adoption(Adoption {
            adopted: true,
            outside: None,
            envelope: Some(ENVELOPE),
        })]
    );
    assert!(hello_settings(&mut server).same_as(&other_settings));

    // Its episode: the adopted limits, baseline, R_bmk and T, bit for bit
    // the simulator's loop of that table.
    let (served, responses) = feed(&mut server, &mut process, &run(9, &other));
    assert_eq!(
        served,
        [Served::Episode {
            id: 9,
            cached: false
        }]
    );
    let (y, u, done) = episode_of(&responses);
    let (sy, su, record) = simulated_loop(&other, gains, 150);
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!((bits(&y), bits(&u)), (bits(&sy), bits(&su)));
    assert_eq!(done.record, record);
    assert!(u.iter().all(|&u| (-10.0..=20.0).contains(&u)));
    assert!(
        u.contains(&20.0),
        "the adopted upper limit binds, not the device's 100"
    );

    // The boot loop's tables are now another loop's; adopting it back
    // restores them.
    let (served, _) = feed(&mut server, &mut process, &run(10, &table(baseline())));
    assert!(matches!(served[..], [Served::Refused(r)] if r.reason == Reason::Settings));
    let (served, _) = feed(&mut server, &mut process, &adopt(&table(baseline())));
    assert_eq!(served, [Served::Adoption { adopted: true }]);
    assert!(hello_settings(&mut server).same_as(&settings()));
}

#[test]
fn a_loop_outside_the_envelope_is_not_adopted_and_says_which_bound() {
    let gains = baseline();
    for (fault, table, bound) in [
        (
            None,
            other_loop(gains, [-10.0, 80.0], 0.5, 150),
            Unadmitted::SampleTime,
        ),
        (
            None,
            other_loop(gains, [-30.0, 80.0], 1.0, 150),
            Unadmitted::Limits,
        ),
        (
            None,
            other_loop(gains, [-10.0, 120.0], 1.0, 150),
            Unadmitted::Limits,
        ),
        (
            None,
            other_loop(gains, [-10.0, 80.0], 1.0, 257),
            Unadmitted::EpisodeTooLong,
        ),
        (
            Some(-15.0),
            other_loop(gains, [-10.0, 80.0], 1.0, 150),
            Unadmitted::FaultOutput,
        ),
    ] {
        let mut server = adopting(fault);
        let (served, responses) = feed(&mut server, &mut StandIn::new(), &adopt(&table));
        assert_eq!(served, [Served::Adoption { adopted: false }], "{bound:?}");
        assert_eq!(
            responses,
            [Response::Adoption(Adoption {
                adopted: false,
                outside: Some(bound),
                envelope: Some(ENVELOPE),
            })]
        );
        // Its own loop stays in force.
        assert!(hello_settings(&mut server).same_as(&settings()));
    }
    // A device without an envelope adopts only its own loop.
    let mut server = server::<AnyRule>();
    let other = other_loop(gains, [-10.0, 80.0], 1.0, 150);
    let (_, responses) = feed(&mut server, &mut StandIn::new(), &adopt(&other));
    assert_eq!(
        responses,
        [Response::Adoption(Adoption {
            adopted: false,
            outside: None,
            envelope: None,
        })]
    );
    let (served, _) = feed(&mut server, &mut StandIn::new(), &adopt(&table(baseline())));
    assert_eq!(served, [Served::Adoption { adopted: true }]);
    // A table that fails its checks is refused as an episode's is.
    let mut broken = other.clone();
    broken[20] ^= 1;
    let (served, _) = feed(&mut adopting(None), &mut StandIn::new(), &adopt(&broken));
    assert!(matches!(served[..], [Served::Refused(r)] if r.reason == Reason::Table));
}

#[test]
fn adopting_needs_protocol_3_and_setpoints_stay_in_the_band() {
    let mut server = adopting(None);
    let mut process = StandIn::new();
    let other = other_loop(baseline(), [-10.0, 80.0], 1.0, 150);
    let mut wire = [0u8; MAX_FRAME + 1];
    let len = encode_as(2, &Request::Adopt(Adopt { table: &other }), &mut wire).unwrap();
    let (served, _) = feed(&mut server, &mut process, &wire[..len]);
    assert!(matches!(served[..], [Served::Refused(r)] if r.reason == Reason::Version));
    assert!(hello_settings(&mut server).same_as(&settings()));
    // An episode's setpoint outside the device's band is refused; inside,
    // it runs.
    for (setpoint, runs) in [(50.0, true), (50.5, false), (-60.0, false)] {
        let request = frame(&Request::RunEpisode(RunEpisode {
            id: 3,
            setpoint,
            supervised: true,
            bumpless_switch: false,
            table: &table(baseline()),
        }));
        let (served, _) = feed(&mut server, &mut process, &request);
        match served[..] {
            [Served::Episode { .. }] => assert!(runs, "{setpoint}"),
            [Served::Refused(r)] => {
                assert!(!runs, "{setpoint}");
                assert_eq!(r.reason, Reason::Setpoint);
            }
            ref other => panic!("{other:?}"),
        }
    }
}

/// A device that reports absolute units runs an adopted loop at its
/// operating point (protocol 4): in deviations from `y_rest`, applying
/// `u_rest + u`, so its episode is the simulator's deviation loop (to f32
/// rounding of the offsets); the envelope's limits and setpoints and the
/// fault output are judged in the device's own units.
#[test]
fn a_loop_at_an_operating_point_runs_in_deviations_from_it() {
    let rest = OperatingPoint { u: 10.0, y: 21.5 };
    let gains = Gains::new(3.0, 9.0, 2.0).unwrap();
    // −10 … 80 from an output of 10 at rest: 0 … 90 of the device's −20 … 100.
    let other = other_loop(gains, [-10.0, 80.0], 1.0, 150);
    let mut server = adopting(Some(0.0));
    let mut process = StandIn {
        rest,
        ..StandIn::new()
    };
    let (served, _) = feed(&mut server, &mut process, &adopt_at(&other, rest));
    assert_eq!(served, [Served::Adoption { adopted: true }]);
    let (y, u, done) = episode_of(&feed(&mut server, &mut process, &run(4, &other)).1);
    // The same loop on the plant in deviations.
    let (sy, su, record) = simulated_loop(&other, gains, 150);
    assert_eq!(y[0], 0.0, "the episode starts at rest: y = y_rest");
    let apart = |a: &[f32], b: &[f32]| {
        a.iter()
            .zip(b)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max)
    };
    assert!(
        apart(&y, &sy) < 1e-4 && apart(&u, &su) < 1e-3,
        "{} {}",
        apart(&y, &sy),
        apart(&u, &su)
    );
    assert_eq!(done.record.switched_at, record.switched_at);
    assert!(u.iter().all(|&u| (-10.0..=80.0).contains(&u)));
    // The same loop at the same rest adopted again (a host does so at
    // every connection) keeps the cache: a repeat is answered from it.
    let (served, _) = feed(&mut server, &mut process, &adopt_at(&other, rest));
    assert_eq!(served, [Served::Adoption { adopted: true }]);
    let (served, _) = feed(&mut server, &mut process, &run(4, &other));
    assert_eq!(
        served,
        [Served::Episode {
            id: 4,
            cached: true
        }]
    );
    // Adopted at zero again, the same table runs on the absolute values:
    // another episode, not the cached one.
    let (served, _) = feed(&mut server, &mut process, &adopt(&other));
    assert_eq!(served, [Served::Adoption { adopted: true }]);
    let (y_abs, ..) = episode_of(&feed(&mut server, &mut process, &run(4, &other)).1);
    assert_eq!(y_abs[0], rest.y);

    // Judged in the device's units: the limits from an output of 30 at
    // rest reach 110; the fault output 0 is −15 from a rest of 15, below
    // the loop's −10; a setpoint of 7.5 from 45 is 52.5, outside ±50.
    for (at, bound) in [
        (OperatingPoint { u: 30.0, y: 0.0 }, Some(Unadmitted::Limits)),
        (
            OperatingPoint { u: 15.0, y: 0.0 },
            Some(Unadmitted::FaultOutput),
        ),
        (OperatingPoint { u: 0.0, y: 45.0 }, None),
    ] {
        let mut server = adopting(Some(0.0));
        let mut process = StandIn {
            rest: at,
            ..StandIn::new()
        };
        let (_, responses) = feed(&mut server, &mut process, &adopt_at(&other, at));
        let adopted = bound.is_none();
        assert_eq!(
            responses,
            [Response::Adoption(Adoption {
                adopted,
                outside: bound,
                envelope: Some(ENVELOPE),
            })],
            "{at:?}"
        );
        if adopted {
            let (served, _) = feed(&mut server, &mut process, &run(5, &other));
            assert!(
                matches!(served[..], [Served::Refused(r)] if r.reason == Reason::Setpoint),
                "{served:?}"
            );
        }
    }
    // An operating point needs protocol 4.
    let mut wire = [0u8; MAX_FRAME + 1];
    let len = encode_as(
        3,
        &Request::AdoptAt(AdoptAt {
            table: &other,
            rest,
        }),
        &mut wire,
    )
    .unwrap();
    let (served, _) = feed(&mut adopting(None), &mut StandIn::new(), &wire[..len]);
    assert!(matches!(served[..], [Served::Refused(r)] if r.reason == Reason::Version));
}

/// The experiments' variants hold their places in an image without them,
/// so `Adopt` and `Adoption` have one number on every device (checked
/// with and without feature `experiments`).
#[test]
fn adopt_and_adoption_keep_their_numbers_with_or_without_the_experiments() {
    let body = |wire: &[u8]| {
        let mut raw = wire[..wire.len() - 1].to_vec();
        let n = cobs::decode_in_place(&mut raw).unwrap();
        raw.truncate(n);
        raw
    };
    let mut wire = [0u8; MAX_FRAME + 1];
    let len = encode(&Request::Adopt(Adopt { table: &[7] }), &mut wire).unwrap();
    assert_eq!(body(&wire[..len])[..2], [PROTOCOL_VERSION, 4]);
    let rest = OperatingPoint::ZERO;
    let len = encode(&Request::AdoptAt(AdoptAt { table: &[7], rest }), &mut wire).unwrap();
    assert_eq!(body(&wire[..len])[..2], [PROTOCOL_VERSION, 5]);
    let adoption = Response::Adoption(Adoption {
        adopted: true,
        outside: None,
        envelope: None,
    });
    let len = encode(&adoption, &mut wire).unwrap();
    assert_eq!(body(&wire[..len])[..2], [PROTOCOL_VERSION, 5]);
    // A request of variant `code` with a little body, to an image built
    // without it, is a request it does not know.
    let unknown_is_malformed = |code: u8| {
        let mut raw = vec![PROTOCOL_VERSION, code, 0, 0];
        let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(&raw);
        raw.extend(crc.to_le_bytes());
        let mut framed = cobs::encode_vec(&raw);
        framed.push(0);
        let (served, _) = feed(&mut server::<AnyRule>(), &mut StandIn::new(), &framed);
        assert!(matches!(served[..], [Served::Refused(r)] if r.reason == Reason::Malformed));
    };
    // A relay request without the experiments.
    if !cfg!(feature = "experiments") {
        unknown_is_malformed(2);
    }
    // A load episode (variant 6) without `load-step`.
    if !cfg!(feature = "load-step") {
        unknown_is_malformed(6);
    }
}

// An episode with a load step after the setpoint step (protocol 5).

#[cfg(feature = "load-step")]
mod load_step {
    use super::*;
    use link_core::{LoadStep, RunLoadEpisode};
    use sim::LoadDisturbance;

    const STEP: LoadStep = LoadStep {
        from: 100,
        size: -12.0,
        weight: 2.5,
    };

    fn run_load(id: u32, table: &[u8], load: LoadStep) -> Vec<u8> {
        frame(&Request::RunLoadEpisode(RunLoadEpisode {
            episode: RunEpisode {
                id,
                setpoint: 7.5,
                supervised: true,
                bumpless_switch: false,
                table,
            },
            load,
        }))
    }

    /// The simulator's episode with the load step, its errors from `from`
    /// on weighed in the supervisor's running reward.
    fn simulated_load(gains: Gains, load: LoadStep) -> (Vec<f32>, Vec<f32>, EpisodeRecord) {
        let supervisor = supervisor()
            .with_cost_weight(load.from, load.weight)
            .unwrap();
        let disturbance = LoadDisturbance {
            start: load.from,
            magnitude: load.size,
            weight: load.weight,
        };
        episode_with_load(pid(), &supervisor, gains, LEN, Some(disturbance))
    }

    #[test]
    fn the_largest_load_episode_fits() {
        let v2 = settings_table(
            &[TableEntry {
                schedule: 0.3,
                gains: baseline(),
            }],
            RuleSettings {
                kind: RuleKind::Combined,
                ..RuleSettings::PAPER
            },
        );
        let request = Request::RunLoadEpisode(RunLoadEpisode {
            episode: RunEpisode {
                id: u32::MAX,
                setpoint: f32::MAX,
                supervised: true,
                bumpless_switch: true,
                table: &v2,
            },
            load: LoadStep {
                from: u32::MAX,
                size: f32::MAX,
                weight: f32::MAX,
            },
        });
        let mut wire = frame(&request);
        assert!(wire.len() <= MAX_FRAME + 1);
        let len = wire.len();
        assert_eq!(decode::<Request>(&mut wire[..len - 1]).unwrap(), request);
    }

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn a_load_episode_is_the_simulators_bit_for_bit() {
        for gains in [baseline(), Gains::new(3.0, 9.0, 2.0).unwrap()] {
            let mut server = server::<AnyRule>();
            let mut process = StandIn::new();
            let (served, responses) =
                feed(&mut server, &mut process, &run_load(3, &table(gains), STEP));
            assert_eq!(
                served,
                [Served::Episode {
                    id: 3,
                    cached: false
                }]
            );
            let (y, u, done) = episode_of(&responses);
            let (sy, su, record) = simulated_load(gains, STEP);
            assert_eq!((bits(&y), bits(&u)), (bits(&sy), bits(&su)));
            assert_eq!(done.record, record);
            // The step moved the loop, and its part weighs 2.5 times.
            let (_, _, plain) = simulated(gains);
            assert!(y[110] > sy[99] + 0.1 || y[110] < sy[99] - 0.1);
            let (mut before, mut after) = (0.0f64, 0.0f64);
            for (n, &v) in y.iter().enumerate() {
                let e2 = f64::from(7.5 - v).powi(2) / f64::from(LEN);
                if n < 100 { before += e2 } else { after += e2 }
            }
            let expected = before + 2.5 * after;
            assert!(
                (f64::from(done.record.running_reward) - expected).abs() < 1e-4 * expected,
                "{} against {expected}",
                done.record.running_reward
            );
            assert_ne!(done.record.running_reward, plain.running_reward);
        }
    }

    #[test]
    fn a_load_step_is_checked_and_keys_the_cache() {
        let mut server = server::<AnyRule>();
        let mut process = StandIn::new();
        let refused = |server: &mut EpisodeServer<'static, AnyRule, 256>, bytes: &[u8]| match &feed(
            server,
            &mut StandIn::new(),
            bytes,
        )
        .0[..]
        {
            [Served::Refused(r)] => r.reason,
            other => panic!("{other:?}"),
        };
        let t = table(baseline());
        for bad in [
            LoadStep { from: LEN, ..STEP },
            LoadStep {
                size: f32::NAN,
                ..STEP
            },
            LoadStep {
                size: f32::INFINITY,
                ..STEP
            },
            LoadStep {
                weight: 0.0,
                ..STEP
            },
            LoadStep {
                weight: -1.0,
                ..STEP
            },
            LoadStep {
                weight: f32::NAN,
                ..STEP
            },
        ] {
            assert_eq!(
                refused(&mut server, &run_load(1, &t, bad)),
                Reason::Load,
                "{bad:?}"
            );
        }
        // Protocol 5's message in version 4 is not one.
        let mut wire = [0u8; MAX_FRAME + 1];
        let request = Request::RunLoadEpisode(RunLoadEpisode {
            episode: RunEpisode {
                id: 1,
                setpoint: 7.5,
                supervised: true,
                bumpless_switch: false,
                table: &t,
            },
            load: STEP,
        });
        let len = encode_as(4, &request, &mut wire).unwrap();
        assert_eq!(refused(&mut server, &wire[..len]), Reason::Version);
        // The cache: the same request again is answered from it; the same
        // id with another step, or without one, runs again.
        let request = run_load(8, &t, STEP);
        feed(&mut server, &mut process, &request);
        let (served, _) = feed(&mut server, &mut process, &request);
        assert_eq!(
            served,
            [Served::Episode {
                id: 8,
                cached: true
            }]
        );
        let other = run_load(8, &t, LoadStep { size: -6.0, ..STEP });
        let (served, _) = feed(&mut server, &mut process, &other);
        assert_eq!(
            served,
            [Served::Episode {
                id: 8,
                cached: false
            }]
        );
        let (served, _) = feed(&mut server, &mut process, &run(8, &t));
        assert_eq!(
            served,
            [Served::Episode {
                id: 8,
                cached: false
            }]
        );
        assert_eq!(process.starts, 3);
    }

    /// Records what the process is given.
    struct Recording(StandIn, Vec<f32>);

    impl Process for Recording {
        fn start_episode(&mut self) {
            self.0.start_episode();
        }
        fn measure(&mut self) -> f32 {
            self.0.measure()
        }
        fn actuate(&mut self, output: f32) {
            self.1.push(output);
            self.0.actuate(output);
        }
    }

    #[test]
    fn the_process_input_with_the_step_stays_within_the_actuators_range() {
        // The device's own loop (limits [-20, 100]) and an adopted one
        // inside the envelope at an operating point: a step of +150 holds
        // the actuator at its top, of −150 at its bottom; the controller's
        // own outputs stay those of the loop.
        for size in [150.0, -150.0] {
            let load = LoadStep { size, ..STEP };
            let mut server = server::<AnyRule>();
            let mut process = Recording(StandIn::new(), Vec::new());
            let mut sent = Vec::new();
            for &b in &run_load(1, &table(baseline()), load) {
                server.receive(b, &mut process, &mut sent).unwrap();
            }
            let applied = &process.1;
            assert_eq!(applied.len(), LEN as usize);
            assert!(applied.iter().all(|u| (-20.0..=100.0).contains(u)));
            let bound = if size > 0.0 { 100.0 } else { -20.0 };
            assert!(
                applied[100..].contains(&bound),
                "{size}: {:?}",
                &applied[100..110]
            );

            let rest = OperatingPoint { u: 30.0, y: 21.0 };
            let gains = Gains::new(3.0, 9.0, 2.0).unwrap();
            let other = other_loop(gains, [-30.0, 40.0], 1.0, 200);
            let mut server = adopting(None);
            let mut process = Recording(
                StandIn {
                    rest,
                    ..StandIn::new()
                },
                Vec::new(),
            );
            let (served, _) = {
                let mut sent = Vec::new();
                let served: Vec<_> = adopt_at(&other, rest)
                    .iter()
                    .filter_map(|&b| server.receive(b, &mut process, &mut sent).unwrap())
                    .collect();
                (served, sent)
            };
            assert_eq!(served, [Served::Adoption { adopted: true }]);
            let mut sent = Vec::new();
            for &b in &run_load(2, &other, load) {
                server.receive(b, &mut process, &mut sent).unwrap();
            }
            let applied = &process.1;
            let [low, high] = ENVELOPE.limits;
            assert!(
                applied.iter().all(|u| (low..=high).contains(u)),
                "{applied:?}"
            );
            assert!(applied[100..].contains(&if size > 0.0 { high } else { low }));
            // Before the step, the loop's own outputs at rest.
            assert!(applied[..100].iter().all(|u| (0.0..=70.0).contains(u)));
        }
    }
}

// The commissioning relay (protocol 6): the device switches and records.

#[cfg(feature = "experiments")]
mod relay {
    use super::*;
    use commission_core::{Progress, Relay, RelayConfig};
    use link_core::{ExperimentDone, ExperimentOutcome, RunRelay};

    /// The paper's plant holds y = 7.5 at u = 25.
    fn config() -> RelayConfig {
        RelayConfig::new(25.0, 10.0, 1000)
            .around(7.5, 0.05)
            .with_lead(0.4)
            .recording_from(1000 - 256)
            .with_safety_band(-50.0, 50.0)
            .with_rest_output(0.0)
    }

    fn relay_frame(version: u8, id: u32, bytes: &[u8]) -> Vec<u8> {
        let mut wire = [0u8; MAX_FRAME + 1];
        let request = Request::RunRelay(RunRelay { id, relay: bytes });
        let len = encode_as(version, &request, &mut wire).unwrap();
        wire[..len].to_vec()
    }

    /// The samples and the end of a relay's answer.
    fn record_of(responses: &[Response]) -> (Vec<f32>, Vec<f32>, ExperimentDone) {
        let (mut y, mut u, mut done) = (Vec::new(), Vec::new(), None);
        for response in responses {
            match response {
                Response::Samples(chunk) => {
                    assert_eq!(chunk.first as usize, y.len());
                    y.extend(&chunk.y);
                    u.extend(&chunk.u);
                }
                Response::ExperimentDone(d) => done = Some(*d),
                other => panic!("{other:?}"),
            }
        }
        (y, u, done.unwrap())
    }

    #[test]
    fn a_relay_over_the_link_is_the_relay_on_the_process_bit_for_bit() {
        let asked = config();
        let (mut server, mut process) = (server::<AnyRule>(), StandIn::new());
        // Relay 9 sent to the server: what it served, and its answer.
        let send = |server: &mut EpisodeServer<'static, AnyRule, 256>, process: &mut StandIn| {
            feed(server, process, &relay_frame(6, 9, &asked.to_bytes()))
        };
        let ran = |cached| [Served::Experiment { id: 9, cached }];
        let (served, responses) = send(&mut server, &mut process);
        assert_eq!(served, ran(false));
        assert_eq!(process.starts, 1, "from the process's start condition");
        let (y, u, done) = record_of(&responses);
        // The same relay here, from rest on the same plant.
        let mut here = StandIn::new();
        here.start_episode();
        let (mut ys, mut us) = ([0.0f32; 256], [0.0f32; 256]);
        let limits = OutputLimits::new(-20.0, 100.0).unwrap();
        let mut relay = Relay::new(&asked, limits, &mut ys, &mut us).unwrap();
        let recorded = loop {
            let sample = relay.update(here.measure());
            here.actuate(sample.output);
            match sample.progress {
                Progress::Running => {}
                Progress::Done(n) => break n,
                other => panic!("{other:?}"),
            }
        };
        assert_eq!(
            done,
            ExperimentDone {
                id: 9,
                cached: false,
                ran: 1000,
                samples: recorded,
                outcome: ExperimentOutcome::Ran,
            }
        );
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!((bits(&y), bits(&u)), (bits(&ys), bits(&us)));
        assert!(u.contains(&35.0) && u.contains(&15.0), "it switched");
        // Sent again: from the cache, the process not run.
        let (served, responses) = send(&mut server, &mut process);
        assert_eq!(served, ran(true));
        assert_eq!(process.starts, 1);
        let (again, _, done) = record_of(&responses);
        assert!(done.cached && bits(&again) == bits(&y));
        // An episode in between: the buffers hold it, so the relay runs again.
        feed(&mut server, &mut process, &run(10, &table(baseline())));
        let (served, _) = send(&mut server, &mut process);
        assert_eq!(served, ran(false));
    }

    #[test]
    fn a_relay_stops_where_y_leaves_the_band_and_says_so() {
        // y rises to 7.5 at u = 25 and beyond under 35: a band at 5 stops it.
        let asked = config().with_safety_band(-1.0, 5.0);
        let (mut server, mut process) = (server::<AnyRule>(), StandIn::new());
        let (_, responses) = feed(
            &mut server,
            &mut process,
            &relay_frame(6, 1, &asked.to_bytes()),
        );
        let (_, _, done) = record_of(&responses);
        assert_eq!(done.outcome, ExperimentOutcome::Aborted(2), "{done:?}");
        assert!(done.ran < 1000 && done.samples == 0, "{done:?}");
    }

    #[test]
    fn a_relay_the_device_cannot_run_is_refused_with_its_reason() {
        let refused = |bytes: &[u8], version: u8| {
            let (served, _) = feed(
                &mut server::<AnyRule>(),
                &mut StandIn::new(),
                &relay_frame(version, 3, bytes),
            );
            match served[..] {
                [Served::Refused(r)] => r.reason,
                ref other => panic!("{other:?}"),
            }
        };
        let ok = config().to_bytes();
        // In a version before 6, whose relay this is not.
        assert_eq!(refused(&ok, 5), Reason::Version);
        // Bytes that are not a relay: too short, a `reverse` of 2.
        assert_eq!(refused(&ok[..40], 6), Reason::Experiment);
        let mut two = ok;
        two[40] = 2;
        assert_eq!(refused(&two, 6), Reason::Experiment);
        // Outputs beyond the device's limits [-20, 100], a run past 2^22.
        let wide = RelayConfig::new(90.0, 20.0, 100).to_bytes();
        assert_eq!(refused(&wide, 6), Reason::Experiment);
        let long = RelayConfig::new(25.0, 10.0, (1 << 22) + 1).to_bytes();
        assert_eq!(refused(&long, 6), Reason::Experiment);
    }

    #[test]
    fn the_relays_bytes_read_back() {
        let asked = config().reverse_acting();
        assert_eq!(RelayConfig::from_bytes(&asked.to_bytes()), Some(asked));
        assert_eq!(RelayConfig::from_bytes(&[0; 42]), None);
    }
}
