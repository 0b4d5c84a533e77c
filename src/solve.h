// solve(): steps and integrations until the goals meet their tolerances, with random restarts.
#pragma once

#include <algorithm>
#include <cmath>
#include <utility>

#include "core.h"

namespace qpik {

namespace detail {

inline double score(const Goals& goals, const double* errors) {
  return std::max(errors[0] / goals.position_tol, errors[1] / goals.orientation_tol);
}

// One attempt from the current configuration: until converged, out of budget or time, or
// stalled (its score fell by less than kStallFactor over kStallIters steps), or failed (a step
// DAQP did not solve, and retry(record) did not either: false, the step not taken).
template <class Retry>
bool attempt(Plan& plan, const Goals& goals, double dt, double damping, const double* adaptive,
             int budget, double deadline, bool may_stall, Attempt& run,
             std::vector<double>& scores, std::vector<double>& record,
             std::vector<double>& scratch, Retry& retry) {
  const mjModel* model = plan.model();
  mjData* data = plan.data();
  const int nq = model->nq, nv = model->nv, size = plan.layout().size;
  run.clear();
  scores.clear();
  double errors[2];
  goal_errors(plan, errors, scratch.data());
  run.history.insert(run.history.end(), errors, errors + 2);
  run.trajectory.insert(run.trajectory.end(), data->qpos, data->qpos + nq);
  scores.push_back(score(goals, errors));
  while (scores.back() > 1.0 && run.steps() < budget && now() < deadline) {
    const int n = static_cast<int>(scores.size());
    if (may_stall && n > kStallIters && scores.back() * kStallFactor > scores[n - 1 - kStallIters])
      break;
    const double start = run.whole ? now() : 0.0;
    if (plan.step(dt, damping, adaptive, record.data()) < 1 && !retry(record.data())) {
      run.score = scores.back();
      return false;
    }
    if (run.whole) run.times.push_back(now() - start);
    const double* dq = record.data() + plan.layout().dq;
    integrate(model, data, dq, plan.previous());
    if (run.whole) {
      run.displacements.insert(run.displacements.end(), dq, dq + nv);
      run.records.insert(run.records.end(), record.data(), record.data() + size);
      run.trajectory.insert(run.trajectory.end(), data->qpos, data->qpos + nq);
    } else {
      std::copy(data->qpos, data->qpos + nq, run.trajectory.begin());  // the last alone
    }
    goal_errors(plan, errors, scratch.data());
    run.history.insert(run.history.end(), errors, errors + 2);
    scores.push_back(score(goals, errors));
  }
  run.score = scores.back();
  return true;
}

}  // namespace detail

// solve() into solution, with run the attempt in progress: both may come from an earlier
// solve, whose buffers are reused (a batch allocates nothing per solve once they have grown).
template <class Draw, class Retry>
void solve_into(Solution& solution, Attempt& run, Plan& plan, const Goals& goals,
                const Restarts& restarts, double dt, double damping, const double* adaptive,
                int max_iters, double deadline, Draw&& draw, Retry&& retry) {
  const mjModel* model = plan.model();
  mjData* data = plan.data();
  const int nq = model->nq;
  solution.best.clear();
  solution.attempts = solution.total_iterations = solution.failed_attempts = 0;
  int largest = 1;  // the largest task's error, for goal_errors
  for (int t = 0; t < plan.task_count(); ++t) largest = std::max(largest, plan.task(t).size());
  std::vector<double> scores, record(plan.layout().size), scratch(largest);
  std::vector<double> uniforms;
  std::size_t used = 0;
  bool have_best = false;
  int budget = max_iters;
  for (int attempt = 0; attempt <= restarts.count; ++attempt) {
    solution.attempts = attempt + 1;
    if (attempt > 0) {
      const std::size_t joints = restarts.qpos.size();
      if (used + joints > uniforms.size()) {
        uniforms = draw(8 * joints);
        used = 0;
      }
      mju_copy(data->qpos, model->qpos0, nq);
      for (std::size_t i = 0; i < joints; ++i) {
        const double low = restarts.low[i], high = restarts.high[i];
        data->qpos[restarts.qpos[i]] = low + (high - low) * uniforms[used++];
      }
      forget_previous(model->nv, plan.previous());  // a jump, as Configuration.update
      mj_kinematics(model, data);
      mj_comPos(model, data);
    }
    if (!detail::attempt(plan, goals, dt, damping, adaptive, budget, deadline,
                         restarts.count > attempt, run, scores, record, scratch, retry)) {
      ++solution.failed_attempts;
    }
    budget -= run.steps();
    if (!have_best || run.score < solution.best.score) {
      std::swap(run, solution.best);
      have_best = true;
    }
    if (solution.best.score <= 1.0 || budget <= 0 || now() >= deadline) break;
  }
  solution.total_iterations = max_iters - budget;
  const double* last = solution.best.trajectory.data() + solution.best.trajectory.size() - nq;
  mju_copy(data->qpos, last, nq);
  forget_previous(model->nv, plan.previous());
  mj_kinematics(model, data);
  mj_comPos(model, data);
}

template <class Draw, class Retry>
Solution solve(Plan& plan, const Goals& goals, const Restarts& restarts, double dt,
               double damping, const double* adaptive, int max_iters, double deadline,
               Draw&& draw, Retry&& retry) {
  Solution solution;
  Attempt run;
  solve_into(solution, run, plan, goals, restarts, dt, damping, adaptive, max_iters, deadline,
             draw, retry);
  return solution;
}

}  // namespace qpik
