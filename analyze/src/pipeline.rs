//! The frame pipeline of one trajectory: frames are read in order on one thread, measured on
//! rayon's pool in any order, and added into the tables in stream order.
//!
//! ## Threads, and who waits on whom
//! - The **reader** (a scoped `std` thread) decodes the next frame into a free [`Slot`] and hands
//!   the slot to rayon's global pool as a task (`rayon::spawn`, which never waits). It waits only
//!   for a free slot: there are at most [`slots`] per file, so at most that many frames are decoded
//!   and held at once, whatever the file's length.
//! - A **task** (a pool worker) checks and measures its frame: the row of the frames table (energy,
//!   spins: [`FrameMeter`]) and the frame's height spectrum ([`HeightTransform`]), with tools taken
//!   from the file's spares (made when none is spare, so about one set per pool thread), then sends
//!   the slot to the collector on an unbounded channel. Tasks never wait on anything (the kernels they
//!   call split their blocks over the same pool with rayon's own joins), so the pool always drains.
//! - The **collector** is the calling thread (a file pipeline of `crate::reduce`, never a pool
//!   worker). It waits for the slot of the next frame in stream order, adds its row, spectrum and
//!   snapshot, and returns the previous slot to the reader. When the reader stops (end of file, a
//!   read error) and every task has reported, the channel closes and the collector joins the reader.
//! - On an error the collector stops, which closes the free-slot channel: the reader stops at its
//!   next wait, and tasks still running finish on their own data and find no one to report to.
//!
//! Each measurement depends on its frame alone and the additions run in stream order, so the
//! tables are the same bits for any number of threads, and the same as feeding the reducers one
//! frame at a time.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, mpsc};

use pucker::energy::Compute;
use pucker::geometry::PeriodicBox;
use pucker::lattice::Lattice;

use crate::error::AnalyzeError;
use crate::formats::{Frame, TrajectoryRead};
use crate::observables::{
    EnergySource, FrameMeter, FramePower, FrameRow, FrameView, FramesTable, HeightSpectrum, HeightTransform, ObservableError,
    Snapshots,
};

/// Slots (frames decoded or in measurement at once) per file: two per pool thread keep every
/// worker busy while the collector adds the results, plus the collector's and the reader's.
pub fn slots() -> usize {
    2 * rayon::current_num_threads() + 2
}

/// One frame on its way through the pipeline, with the buffer of its spectrum (reused for the
/// frames the slot carries after it).
struct Slot {
    index: u64,
    frame: Frame,
    power: Option<FramePower>,
    row: Result<FrameRow, ObservableError>,
}

/// The measuring tools of one task: a [`FrameMeter`] (with its force field) and a
/// [`HeightTransform`].
struct Tools {
    meter: FrameMeter,
    transform: Option<HeightTransform>,
}

/// The tools of a file's tasks: made when a task finds none spare, so there are as many as tasks
/// ever ran at once (about one per pool thread), not one per slot.
struct Workshop {
    lattice: Arc<Lattice>,
    source: EnergySource,
    compute: Compute,
    spectrum: bool,
    spare: Mutex<Vec<Tools>>,
}

impl Workshop {
    fn take(&self) -> Tools {
        let spare = self.spare.lock().unwrap_or_else(|p| p.into_inner()).pop();
        spare.unwrap_or_else(|| Tools {
            meter: FrameMeter::new(Arc::clone(&self.lattice), self.source, self.compute),
            transform: self.spectrum.then(|| HeightTransform::new(&self.lattice)),
        })
    }

    fn put(&self, tools: Tools) {
        self.spare.lock().unwrap_or_else(|p| p.into_inner()).push(tools);
    }
}

impl Slot {
    /// Check and measure the frame (a task's work).
    fn measure(&mut self, workshop: &Workshop) {
        let mut tools = workshop.take();
        let cell = PeriodicBox::new(self.frame.lx, self.frame.ly);
        let view = view_of(&self.frame, &cell);
        self.row = view.checked_from_reader(workshop.lattice.n_nodes(), self.index).and_then(|checked| {
            let row = tools.meter.measure(&checked)?;
            if let (Some(transform), Some(power)) = (tools.transform.as_mut(), self.power.as_mut()) {
                transform.transform(&checked, power);
            }
            Ok(row)
        });
        workshop.put(tools);
    }
}

/// The view of a decoded frame in its box.
pub fn view_of<'a>(frame: &'a Frame, cell: &'a PeriodicBox) -> FrameView<'a> {
    FrameView { step: frame.step, time: frame.time, cell, positions: &frame.positions, logged_energy: frame.potential_energy }
}

/// Where the frames of one trajectory go.
pub struct Sinks<'a> {
    /// The frames table.
    pub table: &'a mut FramesTable,
    /// The height spectrum, if wanted.
    pub spectrum: Option<&'a mut HeightSpectrum>,
    /// The snapshots.
    pub snapshots: &'a mut Snapshots,
}

/// How the stream of frames ended.
pub struct Ending {
    /// The last frame added.
    pub last: Frame,
    /// Why the file ended early (a killed run's partial file), from the reader.
    pub partial: Option<String>,
}

/// Read every frame after `first` from `reader` (opened by [`crate::formats::open_with`], whose
/// frames are checked finite), measure them with energies from `source` (recomputed, where it
/// does, by the kernel of precision `compute`), and
/// add them with `first` into `sinks` in stream order; `on_frame` is called after each frame is
/// added. Errors of the frames are mapped by `observe` (which names the file).
pub fn run(
    reader: &mut dyn TrajectoryRead,
    first: Frame,
    lattice: &Arc<Lattice>,
    source: EnergySource,
    compute: Compute,
    sinks: Sinks<'_>,
    on_frame: impl Fn(),
    observe: impl Fn(ObservableError) -> AnalyzeError,
) -> Result<Ending, AnalyzeError> {
    debug_assert!(rayon::current_thread_index().is_none(), "the collector must not be a pool worker");
    let capacity = slots();
    let want_spectrum = sinks.spectrum.is_some();
    let n_side = lattice.n_side();
    let workshop = Arc::new(Workshop { lattice: Arc::clone(lattice), source, compute, spectrum: want_spectrum, spare: Mutex::new(Vec::new()) });
    let (free, free_slots) = mpsc::channel::<Slot>();
    let (done, measured) = mpsc::channel::<Slot>();
    std::thread::scope(|scope| {
        let reader = scope.spawn(move || -> Result<Option<String>, AnalyzeError> {
            let (mut made, mut index) = (0, 0);
            let mut next = Some(first);
            loop {
                let mut slot = match free_slots.try_recv() {
                    Ok(slot) => slot,
                    // The collector stopped (on an error): nothing more is wanted.
                    Err(mpsc::TryRecvError::Disconnected) => return Ok(None),
                    Err(mpsc::TryRecvError::Empty) if made < capacity => {
                        made += 1;
                        let power = want_spectrum.then(|| FramePower::new(n_side));
                        Slot { index: 0, frame: Frame::new(), power, row: Ok(FrameRow::default()) }
                    }
                    Err(mpsc::TryRecvError::Empty) => match free_slots.recv() {
                        Ok(slot) => slot,
                        Err(_) => return Ok(None),
                    },
                };
                slot.index = index;
                match next.take() {
                    Some(frame) => slot.frame = frame,
                    None if !reader.read_next(&mut slot.frame)? => return Ok(reader.partial().map(str::to_string)),
                    None => {}
                }
                index += 1;
                let (done, workshop) = (done.clone(), Arc::clone(&workshop));
                rayon::spawn(move || {
                    slot.measure(&workshop);
                    // A send fails only once the collector has stopped on an error.
                    let _ = done.send(slot);
                });
            }
        });
        let collected = collect(&measured, sinks, free, &on_frame, &observe);
        drop(measured);
        let read = reader.join().unwrap_or_else(|_| Err(AnalyzeError::Data("the reader thread failed".into())));
        let last = collected?;
        Ok(Ending { last, partial: read? })
    })
}

/// Add the measured slots in stream order; returns the last frame.
fn collect(
    measured: &mpsc::Receiver<Slot>,
    sinks: Sinks<'_>,
    free: mpsc::Sender<Slot>,
    on_frame: &impl Fn(),
    observe: &impl Fn(ObservableError) -> AnalyzeError,
) -> Result<Frame, AnalyzeError> {
    let Sinks { table, mut spectrum, snapshots } = sinks;
    let mut waiting: BTreeMap<u64, Slot> = BTreeMap::new();
    let mut previous: Option<Slot> = None;
    let mut next = 0;
    for slot in measured {
        waiting.insert(slot.index, slot);
        while let Some(mut slot) = waiting.remove(&next) {
            let row = std::mem::replace(&mut slot.row, Ok(FrameRow::default())).map_err(observe)?;
            table.push(&row);
            if let (Some(s), Some(power)) = (spectrum.as_deref_mut(), slot.power.as_ref()) {
                s.add(power);
            }
            let cell = PeriodicBox::new(slot.frame.lx, slot.frame.ly);
            snapshots.feed(&view_of(&slot.frame, &cell)).map_err(observe)?;
            on_frame();
            next += 1;
            // The previous frame is done with; the reader may refill its slot.
            if let Some(done_with) = previous.replace(slot) {
                let _ = free.send(done_with);
            }
        }
    }
    Ok(previous.map(|s| s.frame).unwrap_or_default())
}
