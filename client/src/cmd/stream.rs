//! `ckcmctl runs stream RUN --csv FILE|-`: feeds a `streamed` run its setpoints from
//! `t,x,y` lines (a file, or stdin as they come), in batches over
//! RunService.StreamSetpoints; prints each refused point with its line, then waits for
//! the run's end. Exit 0 only if every point was accepted and the run COMPLETED.

use std::collections::VecDeque;
use std::path::Path;

use ckcm_proto::v1 as pb;
use pb::run_service_client::RunServiceClient;
use tokio::io::{AsyncBufReadExt, BufReader};

use super::session::Session;
use crate::failure::Failure;
use crate::output::print_json;
use crate::stdout::outln;

/// Most points in one message (the daemon's bound is 1024).
pub const BATCH_POINTS: usize = 256;

/// One parsed line: its number (from 1) and its point.
#[derive(Clone, Debug, PartialEq)]
pub struct CsvPoint {
    /// The line's number in its input, from 1.
    pub line: usize,
    /// The setpoint.
    pub point: pb::Setpoint,
}

/// Parses line `line` (numbered from 1) of a `t,x,y` input: `None` for a blank line, a
/// `#` comment or the optional header (`t,x,y`, first line only); an error names the
/// line and the column.
pub fn parse_line(text: &str, line: usize) -> Result<Option<CsvPoint>, String> {
    let trimmed = text.trim();
    if trimmed.is_empty() || trimmed.starts_with('#') {
        return Ok(None);
    }
    let cells: Vec<&str> = trimmed.split(',').map(str::trim).collect();
    if line == 1 && cells.iter().any(|c| c.parse::<f64>().is_err()) {
        // A header is named columns, not numbers.
        let names: Vec<String> = cells.iter().map(|c| c.to_ascii_lowercase()).collect();
        if names == ["t", "x", "y"] || names == ["t_s", "x_m", "y_m"] {
            return Ok(None);
        }
    }
    if cells.len() != 3 {
        return Err(format!(
            "line {line}: expected 3 columns t,x,y, got {}",
            cells.len()
        ));
    }
    let mut values = [0.0; 3];
    for (column, (cell, name)) in cells.iter().zip(["t", "x", "y"]).enumerate() {
        values[column] = cell.parse::<f64>().map_err(|_| {
            format!(
                "line {line}, column {} ({name}): expected a number, got `{cell}`",
                column + 1
            )
        })?;
    }
    Ok(Some(CsvPoint {
        line,
        point: pb::Setpoint {
            t_s: values[0],
            position_m: vec![values[1], values[2]],
            velocity_m_s: Vec::new(),
            acceleration_m_s2: Vec::new(),
        },
    }))
}

/// Every point of a whole file, or the first bad line's error (nothing is sent then).
fn read_file(path: &Path) -> Result<Vec<CsvPoint>, Failure> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Failure::Other(format!("--csv {}: {e}", path.display())))?;
    let mut points = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let parsed = parse_line(line, i + 1)
            .map_err(|e| Failure::Usage(format!("--csv {}: {e}", path.display())))?;
        points.extend(parsed);
    }
    Ok(points)
}

/// Where batches go: the messages, and the lines of each batch for its ack.
type Outbound = (
    tokio::sync::mpsc::Sender<pb::SetpointMessage>,
    tokio::sync::mpsc::Sender<Vec<usize>>,
);

/// Sends one batch; false once the call has gone.
async fn send_batch((tx, lines_tx): &Outbound, batch: Vec<CsvPoint>) -> bool {
    let lines = batch.iter().map(|p| p.line).collect();
    let points = batch.into_iter().map(|p| p.point).collect();
    lines_tx.send(lines).await.is_ok()
        && tx
            .send(pb::SetpointMessage {
                run_id: String::new(),
                lease_id: String::new(),
                points,
                end: false,
            })
            .await
            .is_ok()
}

/// Marks the stream done (the daemon closes the feed: the run ends at its last point);
/// a stream that only stops is a break, and the run starves.
async fn send_end((tx, lines_tx): &Outbound) {
    if lines_tx.send(Vec::new()).await.is_ok() {
        let _ = tx
            .send(pb::SetpointMessage {
                end: true,
                ..pb::SetpointMessage::default()
            })
            .await;
    }
}

/// Streams stdin's lines as they come: a batch is what has arrived, sent as soon as a
/// read would wait (or at [`BATCH_POINTS`]). A bad line is an error.
async fn stream_stdin(out: &Outbound) -> Result<(), String> {
    let mut lines = BufReader::new(tokio::io::stdin()).lines();
    let mut number = 0;
    let mut batch = Vec::new();
    loop {
        let next = if batch.is_empty() {
            lines.next_line().await
        } else {
            let wait = std::time::Duration::from_millis(1);
            match tokio::time::timeout(wait, lines.next_line()).await {
                Ok(next) => next,
                Err(_) => {
                    if !send_batch(out, std::mem::take(&mut batch)).await {
                        return Ok(());
                    }
                    continue;
                }
            }
        };
        let text = match next {
            Ok(Some(text)) => text,
            Ok(None) => break,
            Err(e) => return Err(format!("stdin: {e}")),
        };
        number += 1;
        batch.extend(parse_line(&text, number).map_err(|e| format!("stdin: {e}"))?);
        if batch.len() >= BATCH_POINTS && !send_batch(out, std::mem::take(&mut batch)).await {
            return Ok(());
        }
    }
    if !batch.is_empty() {
        send_batch(out, batch).await;
    }
    Ok(())
}

/// What the acks said, in total.
#[derive(Debug, Default)]
struct Tally {
    accepted: u64,
    refused: u64,
}

/// `ckcmctl runs stream`.
pub async fn stream(s: &Session, run: &str, csv: &Path) -> Result<(), Failure> {
    let run_id = s.resolve_run(run).await?;
    let mut client = RunServiceClient::new(s.channel.clone());
    // Batches on their way; bounded so a slow daemon slows the reader down.
    let (tx, rx) = tokio::sync::mpsc::channel::<pb::SetpointMessage>(8);
    // The lines of each batch sent and not yet acknowledged, oldest first.
    let (lines_tx, mut lines_rx) = tokio::sync::mpsc::channel::<Vec<usize>>(64);
    tx.send(pb::SetpointMessage {
        run_id: run_id.clone(),
        lease_id: s.lease_id(),
        points: Vec::new(),
        end: false,
    })
    .await
    .map_err(|_| Failure::Other("the stream closed before it started".into()))?;
    lines_tx
        .send(Vec::new())
        .await
        .map_err(|_| Failure::Other("the stream closed before it started".into()))?;
    let from_stdin = csv == Path::new("-");
    let file_points = if from_stdin {
        None
    } else {
        Some(read_file(csv)?)
    };
    // A bad stdin line must cut the stream, not end it (an ended request stream is the
    // clean close): the reader hands its sender over instead of dropping it, and the
    // call is dropped first.
    let (cut_tx, mut cut_rx) = tokio::sync::oneshot::channel::<(String, Outbound)>();
    let sender = tokio::spawn(async move {
        let out = (tx, lines_tx);
        match file_points {
            Some(points) => {
                let mut points = points.into_iter().peekable();
                let mut sent = true;
                while sent && points.peek().is_some() {
                    sent = send_batch(&out, points.by_ref().take(BATCH_POINTS).collect()).await;
                }
                if sent {
                    send_end(&out).await;
                }
            }
            None => match stream_stdin(&out).await {
                Ok(()) => send_end(&out).await,
                Err(e) => {
                    let _ = cut_tx.send((e, out));
                }
            },
        }
    });
    let outbound = tokio_stream::wrappers::ReceiverStream::new(rx);
    let mut acks = client.stream_setpoints(outbound).await?.into_inner();
    let mut tally = Tally::default();
    let mut pending: VecDeque<Vec<usize>> = VecDeque::new();
    let mut refusals = Vec::new();
    loop {
        let ack = tokio::select! {
            ack = acks.message() => ack?,
            Ok((e, out)) = &mut cut_rx => {
                // Cancel the call (the daemon sees a broken stream), then let go.
                drop(acks);
                drop(out);
                return Err(Failure::Usage(format!(
                    "{e}; the stream was cut without closing it, so run {run_id} ends SETPOINTS_STARVED"
                )));
            }
        };
        let Some(ack) = ack else { break };
        // The lines of the batch this ack answers (acks come in order).
        while pending.is_empty() {
            match lines_rx.recv().await {
                Some(lines) => pending.push_back(lines),
                None => break,
            }
        }
        let lines = pending.pop_front().unwrap_or_default();
        tally.accepted += u64::from(ack.accepted);
        tally.refused += ack.refused.len() as u64;
        for r in &ack.refused {
            let line = lines.get(r.index as usize).copied().unwrap_or(0);
            if s.json {
                refusals.push(serde_json::json!({
                    "line": line, "field": r.field, "rule": r.rule,
                }));
            } else {
                eprintln!("line {line}: refused: {}: {}", r.field, r.rule);
            }
        }
    }
    sender
        .await
        .map_err(|e| Failure::Other(format!("the reader failed: {e}")))?;
    let run = client
        .wait_run(pb::WaitRunRequest {
            run_id: run_id.clone(),
        })
        .await?
        .into_inner();
    let end = pb::EndReason::try_from(run.end_reason).unwrap_or(pb::EndReason::Unspecified);
    if s.json {
        print_json(&serde_json::json!({
            "run_id": run_id,
            "accepted": tally.accepted,
            "refused": refusals,
            "end_reason": end.as_str_name(),
        }));
    } else {
        outln!(
            "{run_id}: {} points accepted, {} refused; ended {}",
            tally.accepted,
            tally.refused,
            end.as_str_name()
        );
    }
    if end != pb::EndReason::Completed {
        return Err(Failure::RunFaulted(format!(
            "run {run_id} ended {} (not COMPLETED)",
            end.as_str_name()
        )));
    }
    if tally.refused > 0 {
        return Err(Failure::Other(format!(
            "{} of {} points were refused",
            tally.refused,
            tally.accepted + tally.refused
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_parse_with_an_optional_header_and_name_line_and_column() {
        assert_eq!(parse_line("t,x,y", 1), Ok(None));
        assert_eq!(parse_line("# comment", 3), Ok(None));
        assert_eq!(parse_line("   ", 4), Ok(None));
        let p = parse_line(" 0.5, 0.36 ,-0.41", 2).unwrap().unwrap();
        assert_eq!(p.line, 2);
        assert_eq!(p.point.t_s, 0.5);
        assert_eq!(p.point.position_m, vec![0.36, -0.41]);
        assert_eq!(
            parse_line("0.5,zero,1", 7).unwrap_err(),
            "line 7, column 2 (x): expected a number, got `zero`"
        );
        assert_eq!(
            parse_line("0.5,1", 8).unwrap_err(),
            "line 8: expected 3 columns t,x,y, got 2"
        );
        // A header is only the first line.
        assert_eq!(
            parse_line("t,x,y", 5).unwrap_err(),
            "line 5, column 1 (t): expected a number, got `t`"
        );
    }
}
