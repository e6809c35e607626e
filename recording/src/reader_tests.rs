//! The incremental reader: cut files, its buffers, a file followed as it is written.
use super::*;
use crate::RecordingWriter;
use crate::tests::{end_record, paper_run, record};
use ckcm_control::LawKind;
use std::time::Duration;

fn samples_of(reader: RecordingReader) -> Vec<Sample<2>> {
    reader
        .filter_map(|item| match item.unwrap() {
            RecordingItem::Sample(s) => Some(s),
            RecordingItem::Event(_) | RecordingItem::Setpoint(_) => None,
        })
        .collect()
}

#[test]
fn a_cut_file_yields_exactly_the_samples_of_its_complete_chunks() {
    let (path, samples, _) = record(12.0, "reader-cut", Duration::MAX);
    let whole = std::fs::read(&path).unwrap();
    // Where each chunk ends and how many samples it holds, from mcap's own summary.
    let summary = mcap::Summary::read(&whole).unwrap().expect("a summary");
    let mut chunks: Vec<(usize, usize)> = summary
        .chunk_indexes
        .iter()
        .map(|index| {
            let n = summary
                .stream_chunk(&whole, index)
                .unwrap()
                .filter(|m| m.as_ref().unwrap().channel.topic == SAMPLES_TOPIC)
                .count();
            ((index.chunk_start_offset + index.chunk_length) as usize, n)
        })
        .collect();
    chunks.sort();
    assert!(chunks.len() >= 3, "{chunks:?}");
    let cut = path.with_file_name("cut.mcap");
    // The schemas' chunk, then the manifest's: a recording starts with the second.
    let first_end = chunks[1].0;
    let mut offsets: Vec<usize> = chunks
        .iter()
        .flat_map(|&(e, _)| [e - 1, e, e + 1])
        .collect();
    offsets.extend([first_end + 9, whole.len() / 3, whole.len() - 1, whole.len()]);
    for offset in offsets
        .into_iter()
        .filter(|&o| o >= first_end && o <= whole.len())
    {
        std::fs::write(&cut, &whole[..offset]).unwrap();
        let expected: usize = chunks
            .iter()
            .filter(|&&(e, _)| e <= offset)
            .map(|&(_, n)| n)
            .sum();
        let got = samples_of(
            RecordingReader::open(&cut)
                .unwrap_or_else(|e| panic!("cut at {offset} {chunks:?}: {e}")),
        );
        assert_eq!(got.len(), expected, "cut at byte {offset}");
        assert_eq!(got[..], samples[..expected], "cut at byte {offset}");
    }
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}

#[test]
fn the_reader_holds_one_chunk_whatever_the_file_size() {
    let (path, samples, _) = record(20.0, "reader-memory", Duration::MAX);
    assert!(
        std::fs::metadata(&path).unwrap().len() > 3 << 20,
        "several chunks"
    );
    let mut reader = RecordingReader::open(&path).unwrap();
    let (mut n, mut most) = (0, 0);
    while let Some(item) = reader.next() {
        if let RecordingItem::Sample(s) = item.unwrap() {
            assert_eq!(s, samples[n]);
            n += 1;
        }
        most = most.max(reader.buffer_bytes());
    }
    assert_eq!(n, samples.len());
    assert!(reader.is_finished());
    // One compressed chunk and one decompressed chunk (each at most 1 MiB and one
    // message; the compressed one only while it is decompressed), plus the 64 KiB
    // file buffer.
    let bound = 2 * ((1 << 20) + 4096) + (1 << 16);
    // Between chunks the compressed bytes are freed (what stays is at most the last
    // message index record read, 16 bytes a message).
    assert!(
        reader.buffer_bytes() <= (1 << 20) + 4096 + (1 << 16) + (1 << 17),
        "{} bytes held at the end",
        reader.buffer_bytes()
    );
    assert!(most <= bound, "{most} bytes held, bound {bound}");
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}

#[test]
fn a_file_being_written_is_followed_with_resume_without_a_hole_or_duplicate() {
    let (mut engine, manifest, path) = paper_run(LawKind::SynTdeNftsmc, 0.3, "reader-follow");
    let mut writer =
        RecordingWriter::create_with_flush_interval(&path, &manifest, Duration::ZERO).unwrap();
    let mut reader = RecordingReader::open(&path).unwrap();
    let mut written = Vec::new();
    let mut got = Vec::new();
    while let Some(s) = engine.step() {
        writer.sample(&s).unwrap();
        written.push(s);
        if written.len() % 37 == 0 {
            reader.resume().unwrap();
            got.extend(samples_of_now(&mut reader));
        }
    }
    writer
        .finish(&end_record(&engine, written.len() as u64))
        .unwrap();
    reader.resume().unwrap();
    let mut events = Vec::new();
    for item in reader.by_ref() {
        match item.unwrap() {
            RecordingItem::Sample(s) => got.push(s),
            RecordingItem::Event(e) => events.push(e),
            RecordingItem::Setpoint(p) => panic!("a path known ahead has no setpoints: {p:?}"),
        }
    }
    assert_eq!(got, written);
    assert_eq!(events.len(), 1);
    assert_eq!((events[0].kind.as_str(), events[0].tick), ("end", 300));
    assert!(reader.is_finished());
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}

fn samples_of_now(reader: &mut RecordingReader) -> Vec<Sample<2>> {
    let mut out = Vec::new();
    for item in reader.by_ref() {
        if let RecordingItem::Sample(s) = item.unwrap() {
            out.push(s);
        }
    }
    out
}
