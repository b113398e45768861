#pragma once
// FFTW's memory and plans as RAII objects, shared by the excitation signals and the Welch
// estimator. FFTW's planner is global state: plans are made and destroyed under one lock.

#include <fftw3.h>

#include <algorithm>
#include <cstddef>
#include <memory>
#include <mutex>
#include <new>
#include <type_traits>

namespace metabeam::internal {

// The one lock around FFTW's planner (fftw_plan_*, fftw_destroy_plan) in the whole library.
inline std::mutex& FftwPlannerLock() {
  static std::mutex mutex;
  return mutex;
}

// Memory from fftw_malloc, aligned as FFTW's SIMD codelets want it.
struct FftwFree {
  void operator()(void* p) const { fftw_free(p); }
};

template <typename T>
std::unique_ptr<T[], FftwFree> FftwArray(std::size_t n) {
  T* p = static_cast<T*>(fftw_malloc(sizeof(T) * std::max<std::size_t>(n, 1)));
  if (p == nullptr) throw std::bad_alloc();
  return std::unique_ptr<T[], FftwFree>(p);
}

// A plan destroyed under the planner lock.
struct PlanDeleter {
  void operator()(fftw_plan p) const {
    std::lock_guard<std::mutex> lock(FftwPlannerLock());
    fftw_destroy_plan(p);
  }
};
using Plan = std::unique_ptr<std::remove_pointer_t<fftw_plan>, PlanDeleter>;

}  // namespace metabeam::internal
