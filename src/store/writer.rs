//! The store's own thread: the one write connection of a process, so that
//! no caller's thread (least of all the UI's) runs SQLite writes or waits
//! on fsync unless it asks to, and every write of the process is in one
//! order.
//!
//! [`StoreWriter::call`] runs a closure on the store thread and waits for
//! its answer (the daemon waits: the ack must follow the commit; the live
//! view's editor waits on its worker thread, never on the UI's);
//! [`StoreWriter::send`] runs one without waiting (the placement stage's
//! work after a shot's commit).
//!
//! A change of a trip's state made in this process (the live view's
//! station bar, a simulated surveyor's words) is told to the trip's
//! listeners ([`StoreWriter::listen`], the placement stage) by
//! [`StoreWriter::call_telling`], on the store thread right after it
//! commits: a listener hears it before any later job runs. Changes made by
//! other processes are not told; a listener learns of them from the write
//! connection's `data_version` (which moves only for other connections'
//! commits).
//!
//! It decides nothing: what is written is the callers'.

use std::path::Path;
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use super::{Store, StoreError, TripId, TripState};

type Job = Box<dyn FnOnce(&mut Store) + Send>;

/// What reaches the store thread: a job, or the word to close the file
/// once every job before it is done.
enum Message {
    Job(Job),
    Close,
}

/// Hears a trip's state after a change made in this process, on the store
/// thread; returns `false` to stop listening.
pub type TripListener = Box<dyn FnMut(&mut Store, &TripState) -> bool + Send>;

/// A handle to the store thread. Clone it freely; the thread ends when the
/// last handle is dropped or [`StoreThread::join`] closes it, after
/// finishing every job sent before.
#[derive(Clone)]
pub struct StoreWriter {
    tx: mpsc::Sender<Message>,
    listeners: Arc<Mutex<Vec<TripListener>>>,
}

impl std::fmt::Debug for StoreWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("StoreWriter")
    }
}

/// The store thread itself; join it to be sure the file is closed.
pub struct StoreThread {
    tx: mpsc::Sender<Message>,
    handle: Option<JoinHandle<()>>,
}

impl StoreThread {
    /// Closes the file once every job sent so far is done, and waits for
    /// it: handles still held (a window's editor, a surveyor's words) get
    /// [`WriterGone`] from then on.
    pub fn join(mut self) {
        let _ = self.tx.send(Message::Close);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// The store thread has stopped (it panicked or was shut down).
#[derive(Debug, thiserror::Error)]
#[error("the station log's writer thread has stopped")]
pub struct WriterGone;

impl StoreWriter {
    /// Opens the store at `path` on a new thread.
    pub fn spawn(path: &Path) -> Result<(StoreWriter, StoreThread), StoreError> {
        let store = Store::open(path)?;
        let (tx, rx) = mpsc::channel::<Message>();
        let handle = std::thread::Builder::new()
            .name("store-writer".into())
            .spawn(move || {
                let mut store = store;
                while let Ok(Message::Job(job)) = rx.recv() {
                    job(&mut store);
                }
                drop(store);
            })
            .map_err(|e| StoreError::Sql(rusqlite::Error::ToSqlConversionFailure(Box::new(e))))?;
        Ok((
            StoreWriter {
                tx: tx.clone(),
                listeners: Arc::default(),
            },
            StoreThread {
                tx,
                handle: Some(handle),
            },
        ))
    }

    /// Runs `f` on the store thread and returns its result.
    pub fn call<R: Send + 'static>(
        &self,
        f: impl FnOnce(&mut Store) -> R + Send + 'static,
    ) -> Result<R, WriterGone> {
        let (rtx, rrx) = mpsc::sync_channel(1);
        self.tx
            .send(Message::Job(Box::new(move |s| {
                let _ = rtx.send(f(s));
            })))
            .map_err(|_| WriterGone)?;
        rrx.recv().map_err(|_| WriterGone)
    }

    /// Runs `f` on the store thread without waiting.
    pub fn send(&self, f: impl FnOnce(&mut Store) + Send + 'static) -> Result<(), WriterGone> {
        self.tx
            .send(Message::Job(Box::new(f)))
            .map_err(|_| WriterGone)
    }

    /// [`call`](Self::call) for a change of a trip's state: `f` returns
    /// its result and the trip it changed (`None`: nothing changed), and
    /// the trip's state after it is told to every listener before the
    /// answer comes back, on the store thread, so that no later job runs
    /// before they have heard it. A trip whose state cannot be read is
    /// said on stderr and not told (its listeners read it again when the
    /// next shot comes).
    pub fn call_telling<R: Send + 'static>(
        &self,
        f: impl FnOnce(&mut Store) -> (R, Option<TripId>) + Send + 'static,
    ) -> Result<R, WriterGone> {
        let listeners = self.listeners.clone();
        self.call(move |s| {
            let (r, trip) = f(s);
            if let Some(trip) = trip {
                tell(s, &listeners, trip);
            }
            r
        })
    }

    /// Adds a listener of the trips' changes made in this process.
    pub fn listen(&self, listener: TripListener) {
        if let Ok(mut l) = self.listeners.lock() {
            l.push(listener);
        }
    }
}

/// Tells every listener `trip`'s state; drops those that stopped.
fn tell(s: &mut Store, listeners: &Mutex<Vec<TripListener>>, trip: TripId) {
    let Ok(mut l) = listeners.lock() else { return };
    if l.is_empty() {
        return;
    }
    match s.trip_state(trip) {
        Ok(state) => l.retain_mut(|hear| hear(s, &state)),
        Err(e) => eprintln!("hedgehog: reading trip {} to tell its logger: {e}", trip.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::edit::Edit;

    #[test]
    fn a_change_is_told_before_the_next_job_runs_and_a_stopped_listener_is_dropped() {
        let dir = std::env::temp_dir().join(format!("hedgehog-writer-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let (w, thread) = StoreWriter::spawn(&dir.join("log.sqlite")).unwrap();
        let heard: Arc<Mutex<Vec<TripState>>> = Arc::default();
        let h = heard.clone();
        w.listen(Box::new(move |_, st| {
            h.lock().unwrap().push(st.clone());
            true
        }));
        let calls = Arc::new(Mutex::new(0));
        let c = calls.clone();
        w.listen(Box::new(move |_, _| {
            *c.lock().unwrap() += 1;
            false
        }));
        let trip = w
            .call_telling(|s| {
                let t = s.trip_for_logging("day 1").unwrap();
                let st = s.station_or_new(t, "A7").unwrap();
                s.edit(&Edit::SetCurrentStation {
                    trip: t,
                    station: Some(st),
                })
                .unwrap();
                (t, Some(t))
            })
            .unwrap();
        // Heard on the store thread, before the answer came back.
        let got = heard.lock().unwrap().clone();
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].trip, trip);
        assert_eq!(got[0].current.as_deref(), Some("A7"));
        assert!(got[0].current_edit > 0);
        w.call_telling(move |s| {
            s.edit(&Edit::SetNextStation {
                trip,
                name: Some("B1".into()),
            })
            .unwrap();
            ((), Some(trip))
        })
        .unwrap();
        // Nothing changed: nothing told.
        w.call_telling(|_| ((), None)).unwrap();
        let got = heard.lock().unwrap().clone();
        assert_eq!(got.len(), 2);
        assert_eq!(got[1].next.as_deref(), Some("B1"));
        assert_eq!(
            *calls.lock().unwrap(),
            1,
            "a listener that stopped is not told again"
        );
        // Joined with a handle still held: closed, and the handle says so.
        thread.join();
        assert!(w.call(|_| ()).is_err());
    }
}
