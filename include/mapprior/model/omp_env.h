#pragma once
// OpenMP wait policy for shared machines. libgomp's default spins at every barrier; when the
// cores are shared (other jobs, a second trainer), spinning threads take time from the working
// ones: training measured 2.0-2.7 samples/s with the default and 8-9 with OMP_WAIT_POLICY=PASSIVE
// on two busy cores. libgomp reads the variable once at load time, so setting it later has no
// effect: the process must be started again with it.
//
//   int main(int argc, char** argv) { reexec_with_passive_omp_wait(); ... }   // first thing
namespace mapprior {

// If OMP_WAIT_POLICY is unset, sets it to PASSIVE and re-executes this process with the same
// arguments (/proc/self/exe, /proc/self/cmdline); returns only when nothing was done (already
// set, or re-exec impossible). A user's explicit OMP_WAIT_POLICY is respected.
void reexec_with_passive_omp_wait();

}  // namespace mapprior
