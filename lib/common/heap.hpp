#pragma once
// How the process's heap treats freed memory. The smoother's fits allocate and free matrices of
// tens of kilobytes to a few megabytes thousands of times an episode (a subset likelihood: its
// factor vectors, Gram products and the m x m covariance). With glibc's defaults a freed block at
// the top of the heap (or of a thread's arena) is given back to the system once it passes the
// trim threshold, and the next allocation faults its pages in again, zeroed: two thirds of
// episode-run's page faults, a stand-alone likelihood 3x slower; over whole runs of episodes the
// gain is within the machine's noise (docs/recon.md "The heap"). The same held for the earlier
// torch::nn learner of dqn-train (~40 % of its time in the kernel), whose updates now allocate
// nothing; this still covers the rest of its process (evaluations, ATen's temporaries).
// The tools keep freed memory instead (cli::run); the libraries never change it themselves.
namespace adfield {

/// Keeps freed memory in the process (trimmed past 1 GiB only; blocks below 32 MiB from the heap).
/// A no-op off glibc. Idempotent; nothing computed depends on it.
void retain_freed_memory();

}  // namespace adfield
