#pragma once
// Two lanes of work for the learner: run(a, b) runs b on a worker thread and a on the caller and
// returns when both are done; with one lane it is a(); b(). Which lane runs a piece never changes
// what it computes, so an update gives the same bits with one lane or two.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <mutex>
#include <thread>
#include <type_traits>
#include <utility>
#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace adfield {

/// Every GEMM on the calling thread (LibTorch's pool, OpenBLAS's and oneDNN's OpenMP team all at
/// one): the lanes give the parallelism, and a single-threaded GEMM gives the same bits whatever
/// the lane count. Called on each lane's thread.
void single_threaded_gemms();

/// A spin-wait pause (x86 PAUSE; nothing elsewhere).
inline void cpu_relax() {
#if defined(__x86_64__)
  _mm_pause();
#endif
}

/// The worker spins briefly between jobs (an update posts several within a millisecond), then
/// sleeps. An exception on either lane is rethrown by run(), the caller's first.
class Lanes {
 public:
  explicit Lanes(bool two);
  ~Lanes();
  Lanes(const Lanes&) = delete;
  Lanes& operator=(const Lanes&) = delete;
  bool two() const { return worker_.joinable(); }

  template <typename A, typename B>
  void run(A&& a, B&& b) {
    if (!worker_.joinable()) {
      a();
      b();
      return;
    }
    fn_ = [](void* ctx) { (*static_cast<std::remove_reference_t<B>*>(ctx))(); };
    ctx_ = &b;
    const std::uint64_t ticket = posted_.load(std::memory_order_relaxed) + 1;
    {
      std::lock_guard<std::mutex> lock(mu_);
      posted_.store(ticket, std::memory_order_release);
    }
    cv_.notify_one();
    std::exception_ptr mine;
    try {
      a();
    } catch (...) {
      mine = std::current_exception();
    }
    for (int k = 0; finished_.load(std::memory_order_acquire) != ticket; ++k) {
      if (k < 4096)
        cpu_relax();
      else
        std::this_thread::yield();
    }
    if (mine) std::rethrow_exception(mine);
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
  }

 private:
  void loop();

  std::thread worker_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::atomic<std::uint64_t> posted_{0}, finished_{0};
  bool quit_ = false;
  void (*fn_)(void*) = nullptr;
  void* ctx_ = nullptr;
  std::exception_ptr error_;
};

}  // namespace adfield
