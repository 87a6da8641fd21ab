//! The binning passes on awkward sizes, against plain definitions.

use std::sync::atomic::AtomicU32;
use vibrobed::cpu::scan::exclusive_scan;
use vibrobed::cpu::{scatter, sort_cells};
use vibrobed::host::cpu::NATIVE;

#[test]
fn scan_is_exclusive_prefix_sum_on_awkward_lengths() {
    for n in [0usize, 1, 255, 256, 257, 65_537, 15_071] {
        let values: Vec<u32> = (0..n).map(|i| ((i * 7919) % 13) as u32).collect();
        let got = exclusive_scan(&values);
        let mut acc = 0;
        for i in 0..n {
            assert_eq!(got[i], acc, "n = {n}, index {i}");
            acc += values[i];
        }
        assert_eq!(got[n], acc, "n = {n}: total");
    }
}

#[test]
fn scatter_then_sort_gives_each_cell_its_ids_in_order() {
    for n in [0usize, 1, 257, 15_071] {
        let n_cells = 97;
        let cell_of: Vec<u32> = (0..n)
            .map(|i| ((i * 31 + i / 7) % n_cells) as u32)
            .collect();
        let mut counts = vec![0u32; n_cells];
        for &c in &cell_of {
            counts[c as usize] += 1;
        }
        let start = exclusive_scan(&counts);
        let cursor: Vec<AtomicU32> = (0..n_cells).map(|_| AtomicU32::new(0)).collect();
        let mut sorted = vec![0u32; n];
        scatter::scatter(&NATIVE, &cell_of, &start, &cursor, &mut sorted);
        let counts_atomic: Vec<AtomicU32> = counts.iter().map(|&c| AtomicU32::new(c)).collect();
        sort_cells::sort_cells(&NATIVE, &start, &mut sorted, &counts_atomic, &cursor);
        let zero = |c: &AtomicU32| c.load(std::sync::atomic::Ordering::Relaxed) == 0;
        assert!(
            counts_atomic.iter().chain(&cursor).all(zero),
            "sort_cells leaves counts and cursors zero"
        );
        for c in 0..n_cells {
            let want: Vec<u32> = (0..n as u32)
                .filter(|&i| cell_of[i as usize] == c as u32)
                .collect();
            assert_eq!(
                &sorted[start[c] as usize..start[c + 1] as usize],
                &want[..],
                "n = {n}, cell {c}"
            );
        }
    }
}
