//! Round trips of every message, determinism, and the writer's refusals.

mod common;

use std::io::Cursor;

use common::{Call, play, run_info, script};
use pucker_schema::{
    Compression, Frame, PositionPrecision, Record, SCHEMA_NAME, SCHEMA_VERSION, SchemaError,
    Thermo, TrajectoryReader, TrajectoryWriter, WriterOptions, partial_path,
};

/// The records a reader must return for `calls`: the run info, then every message in call order.
fn expected_records(info: &pucker_schema::RunInfo, calls: &[Call]) -> Vec<Record> {
    let mut stored = info.clone();
    stored.schema_name = SCHEMA_NAME.to_string();
    stored.schema_version = SCHEMA_VERSION;
    let mut records = vec![Record::RunInfo(stored)];
    records.extend(calls.iter().filter_map(|call| match call {
        Call::Frame(frame) => Some(Record::Frame(frame.clone())),
        Call::Thermo(thermo) => Some(Record::Thermo(*thermo)),
        Call::Checkpoint(checkpoint) => Some(Record::Checkpoint(checkpoint.clone())),
        Call::Flush => None,
    }));
    records
}

fn write_file(
    dir: &std::path::Path,
    precision: PositionPrecision,
    compression: Compression,
) -> (std::path::PathBuf, Vec<Record>) {
    let info = run_info(4, precision);
    let calls = script(4, precision, 60, 1);
    let path = dir.join("run.mcap");
    let mut writer =
        TrajectoryWriter::create_file(&path, &info, &WriterOptions { compression }).unwrap();
    assert!(partial_path(&path).exists(), "writing goes to PATH.partial");
    assert!(!path.exists(), "PATH appears only on finish");
    play(&mut writer, &calls).unwrap();
    assert_eq!(writer.finish_file().unwrap(), path);
    assert!(
        path.exists() && !partial_path(&path).exists(),
        "finish renames PATH.partial to PATH"
    );
    (path, expected_records(&info, &calls))
}

fn read_all(path: &std::path::Path) -> Vec<Record> {
    let mut reader = TrajectoryReader::open(path).unwrap();
    let records: Vec<Record> = reader.by_ref().map(Result::unwrap).collect();
    assert!(
        reader.is_complete(),
        "a finished file reads through its footer"
    );
    records
}

#[test]
fn f32_run_round_trips_with_f32_rounding_and_everything_else_exact() {
    let dir = tempfile::tempdir().unwrap();
    let (path, expected) = write_file(dir.path(), PositionPrecision::F32, Compression::Zstd);
    let records = read_all(&path);
    // Exact equality of every field: the f32 frames were built by `Frame::from_positions`, so
    // equality here means the stored f32 values came back bit for bit.
    assert_eq!(records, expected);

    // And the f32 values are the input rounded to nearest: |x32 - x| <= ulp(x)/2 = |x| 2^-24.
    let mut noise = common::Noise::new(99);
    let exact = common::positions(4, &mut noise);
    let frame = Frame::from_positions(0, 0.0, 4.0, 4.0, &exact, PositionPrecision::F32);
    for (&stored, &x) in frame.positions_f32.iter().zip(&exact) {
        let error = (f64::from(stored) - x).abs();
        assert!(
            error <= x.abs() * f64::powi(2.0, -24),
            "{stored} vs {x}: error {error}"
        );
    }
    let n_frames = records
        .iter()
        .filter(|r| matches!(r, Record::Frame(_)))
        .count();
    assert_eq!(n_frames, 13, "frames at steps 0, 5, …, 60");
}

#[test]
fn f64_run_round_trips_exactly_uncompressed() {
    let dir = tempfile::tempdir().unwrap();
    let (path, expected) = write_file(dir.path(), PositionPrecision::F64, Compression::None);
    let records = read_all(&path);
    assert_eq!(records, expected);
    let Record::Frame(frame) = &records[2] else {
        panic!("record 2 is the step-0 frame")
    };
    assert!(frame.positions_f32.is_empty() && frame.positions_f64.len() == 48);
    let mut widened = Vec::new();
    frame.positions().copy_to_f64(&mut widened);
    assert_eq!(widened, frame.positions_f64);
    assert_eq!(
        frame.positions().node(15),
        Some([widened[45], widened[46], widened[47]])
    );
    assert_eq!(frame.positions().node(16), None);
}

fn bytes_of(precision: PositionPrecision, compression: Compression) -> Vec<u8> {
    let info = run_info(4, precision);
    let mut writer = TrajectoryWriter::with_options(
        Cursor::new(Vec::new()),
        &info,
        &WriterOptions { compression },
    )
    .unwrap();
    play(&mut writer, &script(4, precision, 60, 1)).unwrap();
    writer.finish().unwrap().into_inner()
}

#[test]
fn same_messages_give_same_bytes() {
    for compression in [Compression::Zstd, Compression::None] {
        let first = bytes_of(PositionPrecision::F32, compression);
        let second = bytes_of(PositionPrecision::F32, compression);
        assert_eq!(first, second, "{compression:?}");
    }
    assert_ne!(
        bytes_of(PositionPrecision::F32, Compression::Zstd),
        bytes_of(PositionPrecision::F32, Compression::None),
        "the compression option takes effect"
    );
    // A file written to disk through PartialFile has the same bytes as one written to memory.
    let dir = tempfile::tempdir().unwrap();
    let (path, _) = write_file(dir.path(), PositionPrecision::F32, Compression::Zstd);
    assert_eq!(
        std::fs::read(path).unwrap(),
        bytes_of(PositionPrecision::F32, Compression::Zstd)
    );
}

#[test]
fn writer_refuses_invalid_messages() {
    let info = run_info(4, PositionPrecision::F32);
    let mut writer = TrajectoryWriter::create(Cursor::new(Vec::new()), &info).unwrap();
    let good = Frame::from_positions(3, 0.003, 4.0, 4.0, &vec![0.5; 48], PositionPrecision::F32);
    writer.write_frame(&good).unwrap();

    let reason = |err: SchemaError| match err {
        SchemaError::Invalid { reason, .. } => reason,
        other => panic!("expected Invalid, got {other}"),
    };
    let mut nan = good.clone();
    nan.positions_f32[17] = f32::NAN;
    assert_eq!(
        reason(writer.write_frame(&nan).unwrap_err()),
        "frame at step 3: positions_f32[17] (node 5) is NaN"
    );
    let mut short = good.clone();
    short.positions_f32.pop();
    assert_eq!(
        reason(writer.write_frame(&short).unwrap_err()),
        "frame at step 3: positions_f32 has 47 values, expected 3 N = 48"
    );
    let wide = Frame::from_positions(3, 0.003, 4.0, 4.0, &vec![0.5; 48], PositionPrecision::F64);
    assert_eq!(
        reason(writer.write_frame(&wide).unwrap_err()),
        "frame at step 3: positions_f64 is filled but the run stores f32"
    );
    let mut flat = good.clone();
    flat.ly = 0.0;
    assert!(reason(writer.write_frame(&flat).unwrap_err()).contains("not positive"));
    let hot = Thermo {
        step: 4,
        kinetic_energy: f64::INFINITY,
        ..Thermo::default()
    };
    assert_eq!(
        reason(writer.write_thermo(&hot).unwrap_err()),
        "thermo at step 4: kinetic_energy is inf"
    );

    let mut no_layout = info.clone();
    no_layout.layout = 0;
    let err = TrajectoryWriter::create(Cursor::new(Vec::new()), &no_layout)
        .err()
        .unwrap();
    assert_eq!(reason(err), "run info: layout is unspecified");
    let mut no_rule = info.clone();
    no_rule.topology_rule.clear();
    let err = TrajectoryWriter::create(Cursor::new(Vec::new()), &no_rule)
        .err()
        .unwrap();
    assert_eq!(reason(err), "run info: topology_rule is empty");

    // The refused messages left no trace: the file holds the run info and the good frame.
    let bytes = writer.finish().unwrap().into_inner();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("refusals.mcap");
    std::fs::write(&path, bytes).unwrap();
    let records = read_all(&path);
    assert_eq!(records.len(), 2);
    assert_eq!(records[1], Record::Frame(good));
}

#[test]
fn schema_fields_are_set_by_the_writer() {
    let mut info = run_info(4, PositionPrecision::F32);
    info.schema_name = "something else".to_string();
    info.schema_version = 99;
    let bytes = {
        let writer = TrajectoryWriter::create(Cursor::new(Vec::new()), &info).unwrap();
        writer.finish().unwrap().into_inner()
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("info.mcap");
    std::fs::write(&path, bytes).unwrap();
    let reader = TrajectoryReader::open(&path).unwrap();
    assert_eq!(reader.run_info().schema_name, SCHEMA_NAME);
    assert_eq!(reader.run_info().schema_version, SCHEMA_VERSION);
    assert_eq!(reader.run_info().config_toml, info.config_toml);
}

#[test]
fn writer_and_reader_can_move_to_another_thread() {
    fn assert_send<T: Send>() {}
    assert_send::<TrajectoryWriter<pucker_schema::PartialFile>>();
    assert_send::<TrajectoryReader>();
    assert_send::<pucker_schema::Resumed<pucker_schema::PartialFile>>();
}

#[test]
fn chunks_that_compress_beyond_the_plausible_ratio_read_back() {
    // 200 frames of a flat sheet at the origin: the chunk compresses far beyond 16×, so the
    // reader decodes it as a stream instead of trusting the header's size.
    let dir = tempfile::tempdir().unwrap();
    let info = run_info(16, PositionPrecision::F64);
    let path = dir.path().join("flat.mcap");
    let mut writer = TrajectoryWriter::create_file(&path, &info, &WriterOptions { compression: Compression::Zstd }).unwrap();
    let zeros = vec![0.0; 3 * 16 * 16];
    let frames: Vec<Frame> =
        (0..200).map(|step| Frame::from_positions(step, step as f64, 16.0, 16.0, &zeros, PositionPrecision::F64)).collect();
    for frame in &frames {
        writer.write_frame(frame).unwrap();
    }
    writer.finish_file().unwrap();
    let compressed = std::fs::metadata(&path).unwrap().len();
    assert!(compressed * 16 < (200 * zeros.len() * 8) as u64, "{compressed} bytes: not compressed enough to test");
    let back: Vec<Frame> = read_all(&path)
        .into_iter()
        .filter_map(|r| match r {
            Record::Frame(f) => Some(f),
            _ => None,
        })
        .collect();
    assert!(back == frames);
}
