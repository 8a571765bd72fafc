//! Making the calling thread real-time: SCHED_FIFO, CPU affinity, locked and
//! prefaulted memory. Each step reports failure as a warning text so that the
//! caller can go on (degraded) instead of stopping.

use std::io;

/// Run the calling thread under SCHED_FIFO at `priority` (1–99).
pub fn set_fifo(priority: i32) -> Result<(), String> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: pid 0 = the calling thread; `param` is valid.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if rc != 0 {
        return Err(format!(
            "SCHED_FIFO priority {priority} refused ({}); running under the normal scheduler",
            io::Error::last_os_error()
        ));
    }
    Ok(())
}

/// Pin the calling thread to CPU `cpu`.
pub fn pin_to_cpu(cpu: usize) -> Result<(), String> {
    // SAFETY: cpu_set_t is plain data; CPU_SET bounds-checks against its size.
    let rc = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if cpu >= libc::CPU_SETSIZE as usize {
            return Err(format!("CPU {cpu} is out of range"));
        }
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
    };
    if rc != 0 {
        return Err(format!(
            "cannot pin to CPU {cpu} ({}); running unpinned",
            io::Error::last_os_error()
        ));
    }
    Ok(())
}

/// Lock all current and future pages in RAM (`mlockall`).
pub fn lock_memory() -> Result<(), String> {
    // SAFETY: plain system call.
    let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if rc != 0 {
        return Err(format!(
            "mlockall refused ({}); pages may fault in the loop",
            io::Error::last_os_error()
        ));
    }
    Ok(())
}

/// Touch `bytes` of stack below the caller so that the pages exist (and,
/// after `lock_memory`, stay) before the loop runs.
#[inline(never)]
pub fn prefault_stack(bytes: usize) {
    const CHUNK: usize = 16 * 1024;
    #[inline(never)]
    fn touch(left: usize) {
        let mut buf = [0u8; CHUNK];
        std::hint::black_box(&mut buf);
        if left > CHUNK {
            touch(left - CHUNK);
        }
    }
    touch(bytes);
}

/// Ask the kernel's PM QoS for at most `us` µs of CPU wake-up latency
/// (`/dev/cpu_dma_latency`), which keeps the CPUs out of deep idle states:
/// the request holds while the returned file stays open (as cyclictest does).
pub fn hold_cpu_dma_latency(us: i32) -> Result<std::fs::File, String> {
    use std::io::Write;
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/cpu_dma_latency")
        .map_err(|e| {
            format!(
                "cannot open /dev/cpu_dma_latency ({e}); CPU idle states may add wake-up latency"
            )
        })?;
    file.write_all(&us.to_ne_bytes()).map_err(|e| {
        format!("cannot write /dev/cpu_dma_latency ({e}); CPU idle states may add wake-up latency")
    })?;
    Ok(file)
}

/// Apply `priority` (if any), `cpu` (if any) and memory locking to the
/// calling thread; return one warning per step that failed.
pub fn make_realtime(priority: Option<i32>, cpu: Option<usize>, lock: bool) -> Vec<String> {
    let mut warnings = Vec::new();
    if let Some(cpu) = cpu {
        if let Err(w) = pin_to_cpu(cpu) {
            warnings.push(w);
        }
    }
    if lock {
        if let Err(w) = lock_memory() {
            warnings.push(w);
        }
        prefault_stack(256 * 1024);
    }
    if let Some(p) = priority {
        if let Err(w) = set_fifo(p) {
            warnings.push(w);
        }
    }
    warnings
}
