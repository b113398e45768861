#pragma once
// One parallel loop for independent work items that may throw: body(i) for i = 0 … count − 1,
// one item per thread at a time (OpenMP, dynamic schedule), and the first item's exception (by
// index) rethrown on the calling thread once every item has run.

#include <exception>
#include <vector>

namespace metabeam::internal {

template <class Body>
void ParallelFor(int count, Body&& body) {
  std::vector<std::exception_ptr> failures(static_cast<size_t>(count > 0 ? count : 0));
#pragma omp parallel for schedule(dynamic, 1)
  for (int i = 0; i < count; ++i) {
    try {
      body(i);
    } catch (...) {
      failures[static_cast<size_t>(i)] = std::current_exception();
    }
  }
  for (const auto& failure : failures)
    if (failure) std::rethrow_exception(failure);
}

}  // namespace metabeam::internal
