//! `CLOCK_MONOTONIC` in nanoseconds and absolute-deadline sleeps.

/// Nanoseconds on `CLOCK_MONOTONIC` (the same clock in every process, so
/// timestamps compare across processes).
pub fn now_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid out-pointer; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleep until `deadline_ns` on `CLOCK_MONOTONIC` (`TIMER_ABSTIME`), so that
/// the time spent before the call does not shift the wake-up. Returns at once
/// if the deadline has passed; resumes after signals.
pub fn sleep_until(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: valid timespec, null remainder is allowed with TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        if rc != libc::EINTR {
            return;
        }
    }
}

/// Wait until `deadline_ns`: sleep until `spin_ns` before it, then spin on
/// the clock. With `spin_ns = 0` this is `sleep_until`. Returns the time of
/// return [ns].
pub fn wait_until(deadline_ns: u64, spin_ns: u64) -> u64 {
    if spin_ns == 0 {
        sleep_until(deadline_ns);
        return now_ns();
    }
    sleep_until(deadline_ns.saturating_sub(spin_ns));
    loop {
        let t = now_ns();
        if t >= deadline_ns {
            return t;
        }
        std::hint::spin_loop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absolute_sleep_never_returns_early() {
        for spin in [0, 50_000] {
            let deadline = now_ns() + 2_000_000;
            let woke = wait_until(deadline, spin);
            assert!(woke >= deadline, "woke {} ns early", deadline - woke);
        }
        // A deadline in the past returns at once (no sleep of a whole period).
        let before = now_ns();
        sleep_until(before.saturating_sub(1_000_000_000));
        assert!(now_ns() >= before);
    }
}
