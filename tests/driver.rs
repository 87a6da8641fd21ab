//! The driver without IO: what it asks of a host that only counts steps and hands back a bed
//! that does not move (no engine: the test is the driver's decisions alone).

use vibrobed::app::bench::{mixture_a, packed_fill};
use vibrobed::common::model::Model;
use vibrobed::common::reading::Reading;
use vibrobed::sim::driver::{Driver, Due, Failure, Flow, Want};

/// A host of a still bed: every want done at once, and the sequence of wants kept.
fn host(driver: &mut Driver, model: &Model, bed: &Reading, most: usize) -> (Vec<Want>, Flow) {
    let mut seen = Vec::new();
    for _ in 0..most {
        let want = driver.poll();
        seen.push(want);
        match want {
            Want::Advance { steps, .. } => driver.advanced(steps),
            Want::Read { .. } => driver.read(model, 0.0, bed).unwrap(),
            Want::Record(_) => driver.recorded(),
            Want::Flow(flow) => return (seen, flow),
        }
    }
    panic!(
        "the driver asked more than {most} times: {:?}",
        &seen[seen.len() - 5..]
    );
}

fn model(duration: f64) -> Model {
    let mut model = mixture_a(200, true);
    model.scenario.time.duration = duration;
    model.scenario.output.series_interval = duration / 4.0;
    model.scenario.output.snapshot_interval = duration / 2.0;
    model
}

#[test]
fn a_still_bed_settles_after_its_free_fall_time_then_records_at_the_cadence_to_its_end() {
    // Mutation-checked: the driver's settling rule not counted (count_chunk's time left at 0)
    // never settles and the host runs out of asks.
    still_bed(None);
}

#[test]
fn a_host_that_bounds_its_advances_itself_is_asked_up_to_the_next_record() {
    // A GPU ensemble and the page set no piece (u64::MAX). Mutation-checked: the piece added
    // to the step without saturating (it wraps) fails this.
    still_bed(Some(u64::MAX));
}

fn still_bed(piece: Option<u64>) {
    let model = model(0.01);
    let fill = packed_fill(&model);
    let bed = Reading {
        particles: fill.clone(),
        forces: None,
        gas: None,
    };
    let mut driver = Driver::new(&model, &fill);
    if let Some(p) = piece {
        driver.piece = p;
    }
    let chunk = driver.settling.as_ref().unwrap().chunk;
    let (seen, flow) = host(&mut driver, &model, &bed, 100_000);
    assert_eq!(flow, Flow::Done);
    let settled = seen
        .iter()
        .position(|w| matches!(w, Want::Record(d) if d.settled))
        .expect("a settled record");
    let rest: u64 = seen[..settled]
        .iter()
        .map(|w| match w {
            Want::Advance { steps, at_rest } => {
                assert!(at_rest, "an advance while settling with the base moving");
                *steps
            }
            _ => 0,
        })
        .sum();
    // at rest the rms speed is 0: the bed settles at the first chunk past the free-fall time
    let top = fill.iter().map(|p| p.pos[1] as f64).fold(0.0, f64::max);
    let t_fall = (2.0 * top / 9.81).sqrt();
    let expect = (t_fall / (chunk as f64 * model.delta_t)).ceil() as u64 * chunk;
    println!(
        "settled after {rest} steps ({:.4} s; free fall {t_fall:.4} s), {} asks in all",
        driver.settle_time,
        seen.len()
    );
    assert!(
        rest.abs_diff(expect) <= chunk,
        "{rest} steps, {expect} expected"
    );
    // each record asked for after a reading, the rows with the forces
    let mut rows = 0;
    let mut step = 0;
    for pair in seen[settled..].windows(2) {
        if let Want::Advance { steps, at_rest } = pair[0] {
            assert!(!at_rest);
            step += steps;
        }
        if let Want::Record(due) = pair[1] {
            if due.row {
                rows += 1;
                assert_eq!(pair[0], Want::Read { forces: true }, "step {step}");
            }
        }
    }
    let (total, every) = (driver.cadence.total, driver.cadence.series_every);
    println!("{rows} rows over {total} steps, one every {every}");
    assert_eq!(step, total);
    // a row at every multiple of the interval, and one at the end
    let expect = total / every + 1 + !total.is_multiple_of(every) as u64;
    assert_eq!(rows, expect);
}

#[test]
fn a_signal_stops_at_the_next_advance_with_a_checkpoint_and_a_pause_hands_the_turn_back() {
    // Mutation-checked: the signal not heeded while shaking runs the bed to its end.
    let mut m = model(0.01);
    m.scenario.settle.max_time = 0.0;
    let fill = packed_fill(&m);
    let bed = Reading {
        particles: fill.clone(),
        forces: None,
        gas: None,
    };
    let mut driver = Driver::new(&m, &fill);
    // not settling: it has settled before its first step, and says so first
    assert!(matches!(driver.poll(), Want::Record(d) if d.settled));
    driver.recorded();
    driver.pause_at = Some(10);
    let (_, flow) = host(&mut driver, &m, &bed, 1000);
    assert_eq!((flow, driver.step()), (Flow::Paused, 10));
    driver.pause_at = None;
    driver.pause();
    assert_eq!(driver.poll(), Want::Flow(Flow::Paused));
    driver.signal();
    let (seen, flow) = host(&mut driver, &m, &bed, 1000);
    println!("after the signal: {seen:?}");
    assert_eq!(flow, Flow::Stopped(vibrobed::sim::driver::Stop::Signal));
    assert_eq!(driver.step(), 10);
    let ck = Due {
        checkpoint: true,
        ..Due::default()
    };
    assert!(seen.contains(&Want::Record(ck)), "{seen:?}");
    assert_eq!(driver.last_checkpoint, Some(driver.time()));
}

#[test]
fn a_bed_out_of_its_container_fails_its_health_check_at_the_record() {
    // Mutation-checked: the health check of a record's reading taken out lets it pass.
    let mut m = model(0.01);
    m.scenario.settle.max_time = 0.0;
    let fill = packed_fill(&m);
    let mut out = fill.clone();
    out[7].pos[1] = -1.0; // a metre under the base
    let bed = Reading {
        particles: out,
        forces: None,
        gas: None,
    };
    let mut driver = Driver::new(&m, &fill);
    driver.recorded(); // the settled record
    assert_eq!(driver.poll(), Want::Read { forces: true });
    match driver.read(&m, 0.0, &bed) {
        Err(Failure::Health { step, .. }) => {
            let e = driver.read(&m, 0.0, &bed);
            println!("step {step}: failed as it should; read again: {e:?}");
            assert_eq!(step, 0);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_resumed_chunk_that_is_already_whole_ends_there_instead_of_asking_for_no_steps() {
    // A checkpoint whose settling says its chunk is done (done = chunk) must not leave the
    // driver asking for zero steps for ever. Mutation-checked: without the check in
    // decide_settling the host runs out of asks.
    let m = model(0.01);
    let fill = packed_fill(&m);
    let bed = Reading {
        particles: fill.clone(),
        forces: None,
        gas: None,
    };
    let mut settling = vibrobed::sim::Settling::new(&m, &fill).unwrap();
    settling.done = settling.chunk;
    let mut driver = Driver::resumed(&m, Some(settling), 0, 0.0, 0.0);
    let (seen, flow) = host(&mut driver, &m, &bed, 100_000);
    println!("{} asks, first {:?}", seen.len(), seen[0]);
    assert_eq!(seen[0], Want::Read { forces: false });
    assert!(!seen.contains(&Want::Advance {
        steps: 0,
        at_rest: true
    }));
    assert_eq!(flow, Flow::Done);
}
