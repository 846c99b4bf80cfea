//! Rows on their way to rank 0: each other rank sends its rows in order, in messages of at
//! most [`CHUNK_ENTRIES`] entries (one row more if a row alone is larger), and rank 0 hands
//! every row of the matrix, in row order, to a writer. Rank 0 thus holds its own rows and one
//! message, never the whole matrix.
//!
//! A message is `u32` words: the first row, the row count, each row's length, then each
//! entry as (column, value bits, error bar bits), so values (NaN bars included) arrive bit
//! for bit.

use std::io;
use std::ops::Range;

use mpi::traits::{Communicator, Destination, Source};

use super::{DistributedError, World};
use crate::formfactor::{Entry, FormFactorMatrix};

/// Entries per message, about 12 MB.
pub const CHUNK_ENTRIES: usize = 1 << 20;

/// On a rank other than 0: sends the rows `owned` of `matrix` to rank 0.
pub fn send_rows(
    world: &World,
    matrix: &FormFactorMatrix,
    owned: Range<usize>,
) -> Result<(), DistributedError> {
    let to = world.comm().process_at_rank(0);
    let mut start = owned.start;
    while start < owned.end {
        let mut end = start;
        let mut entries = 0usize;
        while end < owned.end && (end == start || entries + row_len(matrix, end) <= CHUNK_ENTRIES) {
            entries += row_len(matrix, end);
            end += 1;
        }
        let words = encode(matrix, start..end, entries)?;
        to.send(&words[..]);
        start = end;
    }
    Ok(())
}

fn row_len(matrix: &FormFactorMatrix, i: usize) -> usize {
    matrix.row(i).0.len()
}

fn encode(
    matrix: &FormFactorMatrix,
    rows: Range<usize>,
    entries: usize,
) -> Result<Vec<u32>, DistributedError> {
    let word = |what, v: usize| {
        u32::try_from(v).map_err(|_| DistributedError::TooLarge { what, value: v })
    };
    let len = entries
        .checked_mul(3)
        .and_then(|e| e.checked_add(2 + rows.len()))
        .ok_or(DistributedError::TooLarge {
            what: "entries in a message",
            value: entries,
        })?;
    let mut words = Vec::with_capacity(len);
    words.push(word("row", rows.start)?);
    words.push(word("rows in a message", rows.len())?);
    for i in rows.clone() {
        words.push(word("row length", row_len(matrix, i))?);
    }
    for i in rows {
        for e in matrix.row_entries(i) {
            words.extend([e.j, e.value.to_bits(), e.stderr.to_bits()]);
        }
    }
    Ok(words)
}

/// On rank 0: calls `row(i, entries)` for every row `0..n` in order, its own rows (`shards[0]`)
/// from `matrix` and every other rank's received from it. After the first error of `row`
/// the remaining messages are still received (the senders must finish) but not passed on;
/// that error is returned.
pub fn gather_rows_in_order(
    world: &World,
    matrix: &FormFactorMatrix,
    shards: &[Range<usize>],
    mut row: impl FnMut(usize, &mut dyn Iterator<Item = Entry>) -> io::Result<()>,
) -> io::Result<()> {
    let mut failed: Option<io::Error> = None;
    let mut pass_on = |i: usize, entries: &mut dyn Iterator<Item = Entry>| {
        if failed.is_none() {
            if let Err(e) = row(i, entries) {
                failed = Some(e);
            }
        }
    };
    for (rank, shard) in shards.iter().enumerate() {
        if rank == 0 {
            for i in shard.clone() {
                pass_on(i, &mut matrix.row_entries(i));
            }
            continue;
        }
        let from = world.comm().process_at_rank(rank as i32);
        let mut next = shard.start;
        while next < shard.end {
            let (words, _) = from.receive_vec::<u32>();
            let rows = match decode(&words, next, shard.end) {
                Ok(rows) => rows,
                Err(why) => {
                    // The sender is no longer in step: waiting would hang every rank.
                    eprintln!("error: rank 0: {why} from rank {rank}");
                    world.comm().abort(1)
                }
            };
            // `decode` returns at least one row, starting at `next`.
            next += rows.len();
            for (i, entries) in rows {
                pass_on(i, &mut entries.into_iter());
            }
        }
    }
    match failed {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// The rows of one message, checked against the row expected next and the shard's end.
fn decode(words: &[u32], expected: usize, end: usize) -> Result<Vec<(usize, Vec<Entry>)>, String> {
    let bad = || format!("malformed row message (expected row {expected})");
    let (&first, &count) = (
        words.first().ok_or_else(bad)?,
        words.get(1).ok_or_else(bad)?,
    );
    let (first, count) = (first as usize, count as usize);
    if first != expected || count == 0 || first + count > end {
        return Err(bad());
    }
    let lens = words.get(2..2 + count).ok_or_else(bad)?;
    let mut at = 2 + count;
    let mut rows = Vec::with_capacity(count);
    for (k, &len) in lens.iter().enumerate() {
        let len = len as usize;
        let body = words.get(at..at + 3 * len).ok_or_else(bad)?;
        at += 3 * len;
        let entries = body
            .chunks_exact(3)
            .map(|w| Entry {
                j: w[0],
                value: f32::from_bits(w[1]),
                stderr: f32::from_bits(w[2]),
            })
            .collect();
        rows.push((first + k, entries));
    }
    if at != words.len() {
        return Err(bad());
    }
    Ok(rows)
}
