#pragma once
// The process-wide worker thread count (from --threads; default: all cores).
//
//   set_thread_count(2);
//   torch::set_num_threads(thread_count());
namespace mapprior {
int thread_count();
void set_thread_count(int n);  // n <= 0 means all cores
}  // namespace mapprior
