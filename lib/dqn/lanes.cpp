// The learner's two lanes (lanes.hpp): the worker thread's loop and the thread controls.
#include "dqn/lanes.hpp"

#include <ATen/Parallel.h>

#include <chrono>

// Thread controls of OpenBLAS (when libblas.so.3 is OpenBLAS) and of the OpenMP runtime oneDNN
// uses; weak, so their absence is harmless.
extern "C" void openblas_set_num_threads(int) __attribute__((weak));
extern "C" void omp_set_num_threads(int) __attribute__((weak));

namespace adfield {

void single_threaded_gemms() {
  at::set_num_threads(1);
  if (openblas_set_num_threads) openblas_set_num_threads(1);
  if (omp_set_num_threads) omp_set_num_threads(1);
}

Lanes::Lanes(bool two) {
  if (two)
    worker_ = std::thread([this] {
      single_threaded_gemms();
      loop();
    });
}

Lanes::~Lanes() {
  if (!worker_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mu_);
    quit_ = true;
    posted_.fetch_add(1, std::memory_order_release);
  }
  cv_.notify_one();
  worker_.join();
}

void Lanes::loop() {
  std::uint64_t seen = 0;
  for (;;) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; posted_.load(std::memory_order_acquire) == seen; ++k) {
      cpu_relax();
      if ((k & 255) == 255 && std::chrono::steady_clock::now() - t0 > std::chrono::microseconds(300)) {
        std::unique_lock<std::mutex> lock(mu_);
        cv_.wait(lock, [&] { return posted_.load(std::memory_order_acquire) != seen; });
      }
    }
    seen = posted_.load(std::memory_order_acquire);
    if (quit_) return;
    try {
      fn_(ctx_);
    } catch (...) {
      error_ = std::current_exception();
    }
    finished_.store(seen, std::memory_order_release);
  }
}

}  // namespace adfield
