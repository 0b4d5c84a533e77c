// The kernels' registry, and what every task kernel shares beyond its weighting (plan.cpp).
#include <stdexcept>
#include <string>

#include "core.h"

namespace qpik {

namespace {

template <class Factory>
void enter(Registry<Factory>& registry, const char* name, Factory make) {
  if (!registry.factories.emplace(name, make).second) registry.clashes.push_back(name);
}

}  // namespace

Registry<TaskFactory>& task_kernels() {
  static Registry<TaskFactory> registry;
  return registry;
}

Registry<LimitFactory>& limit_kernels() {
  static Registry<LimitFactory> registry;
  return registry;
}

KernelRegistrar::KernelRegistrar(const char* name, TaskFactory make) {
  enter(task_kernels(), name, make);
}

KernelRegistrar::KernelRegistrar(const char* name, LimitFactory make) {
  enter(limit_kernels(), name, make);
}

void TaskKernel::set_target(const double*, int size) { expect_target(size, 0); }

bool TaskKernel::goal_error(const State&, double*, double*) { return false; }

void TaskKernel::expect_target(int size, int expected) {
  if (size != expected) {
    throw std::invalid_argument("a target of " + std::to_string(expected) + " values, got " +
                                std::to_string(size));
  }
}

bool TaskKernel::frame_goal_error(const State& state, double* scratch, double* errors) {
  error(state, scratch);
  errors[0] = weighed_norm(scratch, 0, 3);
  errors[1] = weighed_norm(scratch, 3, 6);
  return true;
}

}  // namespace qpik
