//! Live runs put the INS thread first. On two cores the front end, the window optimizer, the camera
//! reader and a full-graph solve can all be runnable at once; at equal priority the INS thread then
//! waits its turn for the CPU, and the IMU-rate output is written late (measured on `robot` in
//! `--realtime`: up to 12 ms, 0.4 % of the poses later than one IMU period, most right after a GNSS
//! fix, while no thread waited on another). The workers lower their own priority (a nice value;
//! no privilege needed), so the INS thread, which needs little CPU, preempts them when a sample
//! comes; as batch threads they do not take the CPU from the thread that wakes them either. A
//! replay is not paced, and leaves the priorities alone.

/// How far a worker steps back: the window optimizer and the front end a little, a full-graph
/// solve (seconds of work whose result is taken whenever it ends) further.
#[derive(Clone, Copy, Debug)]
pub enum Worker {
    Pipeline,
    Background,
}

impl Worker {
    fn nice(self) -> libc::c_int {
        match self {
            Worker::Pipeline => 5,
            Worker::Background => 10,
        }
    }
}

/// Lowers the calling thread's priority when `live` (relative to the process's own nice value).
/// A failure is logged and ignored: the output is then only as punctual as the scheduler makes it.
pub fn step_back(worker: Worker, live: bool) {
    if !live {
        return;
    }
    // SAFETY: gettid, getpriority and setpriority take no pointers; on Linux PRIO_PROCESS with a
    // thread id reads and sets that thread's nice value alone.
    let rc = unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
        let now = libc::getpriority(libc::PRIO_PROCESS, tid);
        libc::setpriority(libc::PRIO_PROCESS, tid, (now + worker.nice()).min(19))
    };
    if rc != 0 {
        log::debug!("cannot lower the priority of thread {:?}: {}", std::thread::current().name(), std::io::Error::last_os_error());
    }
    // A batch thread does not preempt the thread that wakes it: handing the front end a frame
    // or the window a node used to give the woken worker the INS thread's CPU on the spot
    // (measured: the hand-over 0.2-0.6 ms on average, up to 13 ms; 1 ms or more for 8-20 % of
    // the frames). The INS thread still preempts a batch thread when a sample wakes it.
    // SCHED_BATCH keeps the nice value and needs no privilege.
    // SAFETY: a pointer to a live sched_param; pid 0 is the calling thread.
    let rc = unsafe {
        let param = libc::sched_param { sched_priority: 0 };
        libc::sched_setscheduler(0, libc::SCHED_BATCH, &param)
    };
    if rc != 0 {
        log::debug!("cannot make thread {:?} a batch thread: {}", std::thread::current().name(), std::io::Error::last_os_error());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn own_nice() -> libc::c_int {
        // SAFETY: as above.
        unsafe {
            let tid = libc::syscall(libc::SYS_gettid) as libc::id_t;
            libc::getpriority(libc::PRIO_PROCESS, tid)
        }
    }

    fn own_policy() -> libc::c_int {
        // SAFETY: sched_getscheduler takes no pointer; pid 0 is the calling thread.
        unsafe { libc::sched_getscheduler(0) }
    }

    #[test]
    fn a_live_worker_steps_back_and_a_replay_does_not() {
        let (spawner, spawner_policy) = (own_nice(), own_policy());
        let (replay, replay_policy, live, live_policy) = std::thread::spawn(|| {
            let before = own_nice();
            step_back(Worker::Background, false);
            let (replay, replay_policy) = (own_nice() - before, own_policy());
            step_back(Worker::Background, true);
            (replay, replay_policy, own_nice() - before, own_policy())
        })
        .join()
        .expect("the test thread ran");
        assert_eq!((replay, replay_policy), (0, spawner_policy));
        // From nice 0 (a test run's usual) by 10; from a niced run as far as 19 allows.
        assert_eq!(live, 10.min(19 - spawner));
        assert_eq!(live_policy, libc::SCHED_BATCH);
        // The thread that spawned it is untouched.
        assert_eq!((own_nice(), own_policy()), (spawner, spawner_policy));
    }
}
