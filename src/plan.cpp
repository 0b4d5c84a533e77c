// Assembly of the step's QP from the kernels, and its solution by DAQP.
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

extern "C" {
#include <api.h>
}

#include "core.h"

namespace qpik {

namespace {
constexpr double kInfinity = std::numeric_limits<double>::infinity();
constexpr int kDaqpEqual = 5;  // DAQP's sense of an equality row
constexpr Tolerances kStepTolerances{kPrimalTolerance, DAQP_DEFAULT_ETA};

// qpik.qp.conditioning.condition on DAQP's arrays, with the same operations in the same order:
// D_jj = 1/√H_jj clipped into kColumnScales (the largest where H_jj = 0), H ← DHD/σ with
// σ = max diag(DHD), f ← Df/σ, the bounds over D, and each of the rows (m_i, its bounds) times
// r_i = 1/max_j |m_ij D_jj|. D goes to columns, r to row_scales; returns σ.
double condition(int n, int rows, double* hessian, double* linear, double* matrix, double* upper,
                 double* lower, double* columns, double* row_scales) {
  for (int j = 0; j < n; ++j) {
    const double diagonal = hessian[j * n + j];
    columns[j] = diagonal > 0.0 ? 1.0 / std::sqrt(diagonal) : kColumnScales[1];
    columns[j] = std::fmin(std::fmax(columns[j], kColumnScales[0]), kColumnScales[1]);
  }
  double objective = 0.0;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) hessian[i * n + j] = hessian[i * n + j] * columns[i] * columns[j];
    objective = std::fmax(objective, hessian[i * n + i]);
  }
  if (objective == 0.0) objective = 1.0;
  for (int k = 0; k < n * n; ++k) hessian[k] /= objective;
  for (int j = 0; j < n; ++j) {
    linear[j] = linear[j] * columns[j] / objective;
    upper[j] /= columns[j], lower[j] /= columns[j];
  }
  for (int r = 0; r < rows; ++r) {
    double* line = matrix + r * n;
    double largest = 0.0;
    for (int j = 0; j < n; ++j) {
      line[j] *= columns[j];
      largest = std::fmax(largest, std::fabs(line[j]));
    }
    row_scales[r] = largest > 0.0 ? 1.0 / largest : 1.0;
    for (int j = 0; j < n; ++j) line[j] *= row_scales[r];
    upper[n + r] *= row_scales[r], lower[n + r] *= row_scales[r];
  }
  return objective;
}

// The lower triangle of AᵀA (n x n, row-major) and Aᵀb (n) of a (rows x n, row-major) and b,
// each row's products only over the columns from its first to its last nonzero (a unit row's:
// one), or over its span (spans, as TaskKernel::spans gives them) where given: each entry sums the
// same nonzero products in the same row order as mju_mulMatTMat and mju_mulMatTVec, with the same
// mju_addToScl, so it is the same (a zero product changes no sum; a row whose b_r is 0 adds
// nothing to Aᵀb, as mju_mulMatTVec skips it; one whose b_r is not finite adds over all of it,
// where 0 b_r is NaN). The upper triangle is left as it is (mirror fills it where it is read).
void normal_equations(const double* a, const double* b, const int* spans, int rows, int n,
                      double* out, double* product) {
  for (int i = 0; i < n; ++i) mju_zero(out + i * n, i + 1);
  mju_zero(product, n);
  for (int r = 0; r < rows; ++r) {
    const double* line = a + r * n;
    int first = 0, last = n - 1;
    if (spans != nullptr) {
      first = spans[2 * r], last = spans[2 * r + 1];
    } else {
      while (first < n && line[first] == 0.0) ++first;
      while (last > first && line[last] == 0.0) --last;
    }
    if (first == last) {  // a unit row: one product in H
      out[first * n + first] += line[first] * line[first];
    } else {
      for (int i = first; i <= last; ++i) {
        if (line[i] != 0.0) mju_addToScl(out + i * n + first, line + first, line[i], i - first + 1);
      }
    }
    if (b[r] == 0.0) continue;
    if (!std::isfinite(b[r])) {
      mju_addToScl(product, line, b[r], n);
    } else if (first == last) {  // and one in Aᵀb
      product[first] += line[first] * b[r];
    } else {
      mju_addToScl(product + first, line + first, b[r], last - first + 1);
    }
  }
}

// The upper triangle of a symmetric matrix (n x n, row-major) from its lower one.
void mirror(double* matrix, int n) {
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) matrix[i * n + j] = matrix[j * n + i];
  }
}
}  // namespace

TaskKernel::TaskKernel(std::vector<double> cost, double gain, bool regularizer)
    : cost_(std::move(cost)), gain_(gain), regularizer_(regularizer) {
  for (int i = 0; i < size(); ++i) {
    if (cost_[i] > 0.0) kept_.push_back(i);
  }
}

bool TaskKernel::tune(const double* cost, int size, double gain, double lm_damping) {
  if (size != this->size()) {
    throw std::invalid_argument("a cost of " + std::to_string(this->size()) + " values, got " +
                                std::to_string(size));
  }
  int kept = 0;
  for (int i = 0; i < size; ++i) {
    if (cost[i] > 0.0 && (kept >= rows() || kept_[kept++] != i)) return false;
  }
  if (kept != rows()) return false;
  cost_.assign(cost, cost + size);
  gain_ = gain;
  lm_damping_ = lm_damping;
  return true;
}

double TaskKernel::lm_term(const double* target) const {
  if (lm_damping_ == 0.0) return 0.0;
  double squares = 0.0;
  for (int r = 0; r < rows(); ++r) squares += target[r] * target[r];
  return lm_damping_ * squares;
}

void TaskKernel::spans(int nv, int* spans) const {
  int first = 0, last = nv - 1;
  if (columns_) {  // none: a frame that no DOF moves, rows of zeros
    first = columns_->empty() ? 0 : *std::min_element(columns_->begin(), columns_->end());
    last = columns_->empty() ? -1 : *std::max_element(columns_->begin(), columns_->end());
  }
  for (int r = 0; r < rows(); ++r) spans[2 * r] = first, spans[2 * r + 1] = last;
}

// A = W J, b = g W e, on the rows of nonzero cost.
void TaskKernel::residual(const State& state, double* error, double* scratch, double* jacobian,
                          double* target) {
  const int nv = state.model->nv;
  this->error(state, error);
  this->jacobian(state, error, scratch);
  if (columns_) mju_zero(jacobian, rows() * nv);
  for (int r = 0; r < rows(); ++r) {
    const int row = kept_[r];
    const double weight = cost_[row];
    const double* in = scratch + row * nv;
    double* out = jacobian + r * nv;
    if (columns_) {
      for (int j : *columns_) out[j] = in[j] * weight;
    } else {
      for (int j = 0; j < nv; ++j) out[j] = in[j] * weight;
    }
    target[r] = gain_ * weight * error[row];
  }
}

// √(Σ e_r²) over the rows r in [first, last) of nonzero cost, in order (tasks.task.weighed_norm).
double TaskKernel::weighed_norm(const double* error, int first, int last) const {
  double squares = 0.0;
  for (int row : kept_) {
    if (row >= first && row < last) squares += error[row] * error[row];
  }
  return std::sqrt(squares);
}

Plan::Plan(const mjModel* model, mjData* data, double* previous)
    : model_(model), data_(data), previous_(previous) {}

void Plan::finish() {
  Layout& l = layout_;
  const int nv = l.nv = model_->nv;
  int largest = 1;
  for (const auto& task : tasks_) {
    l.errors += task->size();
    l.rows += task->rows();
    largest = std::max(largest, task->size());
  }
  for (const auto& limit : limits_) {
    l.equalities += limit->equalities();
    l.inequalities += limit->inequalities();
    l.bounded += limit->bounded();
  }
  const int constraints = l.equalities + l.inequalities;
  task_levels_.resize(tasks_.size(), 0);
  int levels = 1;
  for (int level : task_levels_) levels = std::max(levels, level + 1);
  level_rows_.assign(levels > 1 ? levels : 0, {});
  if (levels > 1) {
    int row = 0;
    for (std::size_t t = 0; t < tasks_.size(); ++t) {
      for (int r = 0; r < tasks_[t]->rows(); ++r) level_rows_[task_levels_[t]].push_back(row++);
    }
  }
  // A level below the top solves for z (at most nv) with the bounds as rows (at most 2 nv).
  const int rows_in_z = levels > 1 ? constraints + 2 * nv : constraints;
  int at = 0;
  auto take = [&at](int& offset, int count) { offset = at, at += count; };
  take(l.dq, nv);
  take(l.error, l.errors);
  take(l.damping, 1);
  take(l.exitflag, 1);
  take(l.lower, nv);
  take(l.upper, nv);
  take(l.jacobian, l.rows * nv);
  take(l.target, l.rows);
  take(l.eq_matrix, l.equalities * nv);
  take(l.eq_vector, l.equalities);
  take(l.in_matrix, l.inequalities * nv);
  take(l.in_vector, l.inequalities);
  take(l.multipliers, nv + constraints);
  take(l.own_bounds, 2 * l.bounded);
  take(l.in_count, 1);
  take(l.in_labels, l.inequalities);
  l.size = at;

  scratch_.assign(largest * nv, 0.0);
  hessian_.assign(nv * nv, 0.0);
  linear_.assign(nv, 0.0);
  matrix_.assign(std::max(1, rows_in_z * nv), 0.0);
  qp_upper_.assign(nv + rows_in_z, 0.0);
  qp_lower_.assign(nv + rows_in_z, 0.0);
  lam_.assign(nv + rows_in_z, 0.0);
  sense_.assign(nv + rows_in_z, 0);
  labels_.assign(std::max(1, l.inequalities), 0);
  free_jacobian_.assign(std::max(1, l.rows * nv), 0.0);
  free_target_.assign(std::max(1, l.rows), 0.0);
  free_lower_.assign(nv, 0.0);
  free_upper_.assign(nv, 0.0);
  free_rows_.assign(std::max(1, constraints * nv), 0.0);
  free_vectors_.assign(std::max(1, constraints), 0.0);
  x_.assign(nv, 0.0);
  factor_.assign(nv * nv, 0.0);
  free_.assign(nv, 0);
  spans_.assign(std::max(1, 2 * l.rows), 0);
  int* spans = spans_.data();
  for (const auto& task : tasks_) {
    task->spans(nv, spans);
    spans += 2 * task->rows();
  }
  goal_rows_.assign(std::max(1, l.rows * nv), 0.0);
  gram_.assign(std::max(1, std::max(l.rows, nv) * std::max(l.rows, nv)), 0.0);
  residual_.assign(std::max(1, l.rows), 0.0);
  columns_.assign(nv, 0.0);
  row_scales_.assign(std::max(1, rows_in_z), 0.0);
  if (levels > 1) {
    level_jacobian_.assign(std::max(1, l.rows * nv), 0.0);
    level_target_.assign(std::max(1, l.rows), 0.0);
    basis_.assign(std::max(1, nv * nv), 0.0);
    reduced_jacobian_.assign(std::max(1, (l.rows + nv) * nv), 0.0);
    reduced_target_.assign(l.rows + nv, 0.0);
    reduced_rows_.assign(std::max(1, rows_in_z * nv), 0.0);
    reduced_vectors_.assign(std::max(1, rows_in_z), 0.0);
    free_bounds_.assign(2 * nv, 0.0);
    z_.assign(nv, 0.0);
    upper_dofs_.reserve(nv), lower_dofs_.reserve(nv);
  }
  // DAQP's workspace for n variables and m constraints is O(n² + n m) doubles; a first solve
  // that needs more grows the arena once.
  const std::size_t n = nv + 1, m = nv + rows_in_z + 1;
  arena_ = Arena(sizeof(double) * (4 * n * n + 4 * n * m + 16 * m) + 4096);
}

int Plan::step(double dt, double damping, const double* adaptive, double* record) {
  const bool moved = model_->nv > 0 && !std::isnan(previous_[0]);
  const State state{model_, data_, dt, moved ? previous_ : nullptr};
  assemble(state, damping, adaptive, record);
  const Layout& l = layout_;
  const int exitflag = levels() > 1 ? solve_levels(record)
                                    : solve_qp(record, record + l.jacobian, record + l.target,
                                               spans_.data(), l.rows, kStepTolerances);
  record[layout_.exitflag] = exitflag;
  return exitflag;
}

void Plan::assemble(const State& state, double damping, const double* adaptive,
                    double* record) {
  const Layout& l = layout_;
  const int nv = l.nv;
  double* error = record + l.error;
  double* jacobian = record + l.jacobian;
  double* target = record + l.target;
  int goal_rows = 0;
  double lm = 0.0;  // Σ μ_i of the tasks' Levenberg-Marquardt terms
  for (const auto& task : tasks_) {
    task->residual(state, error, scratch_.data(), jacobian, target);
    lm += task->lm_term(target);
    if (adaptive != nullptr && !task->regularizer()) {
      mju_copy(goal_rows_.data() + goal_rows * nv, jacobian, task->rows() * nv);
      goal_rows += task->rows();
    }
    error += task->size();
    jacobian += task->rows() * nv;
    target += task->rows();
  }
  // Adaptive: λ² = λ_min² + max(0, 1 − (σ_min/ε)²) λ_max².
  if (adaptive != nullptr) {
    const double sigma = smallest_singular_value(goal_rows_.data(), goal_rows, nv, gram_.data());
    const double ratio = sigma / adaptive[0];
    const double ramp = std::max(0.0, 1.0 - ratio * ratio);
    damping = std::sqrt(adaptive[2] * adaptive[2] + ramp * adaptive[1] * adaptive[1]);
  }
  if (lm > 0.0) damping = std::sqrt(damping * damping + lm);  // λ² + Σ μ_i
  record[l.damping] = damping;

  double* lower = record + l.lower;
  double* upper = record + l.upper;
  std::fill(lower, lower + nv, -kInfinity);
  std::fill(upper, upper + nv, kInfinity);
  double* own = record + l.own_bounds;
  double* eq_matrix = record + l.eq_matrix;
  double* eq_vector = record + l.eq_vector;
  double* in_matrix = record + l.in_matrix;
  double* in_vector = record + l.in_vector;
  double* in_labels = record + l.in_labels;
  int inequalities = 0, first_label = 0;
  auto intersect = [lower, upper](const LimitKernel& limit, const double* box) {
    const int n = limit.bounded();
    const int* dofs = limit.dofs();
    for (int i = 0; i < n; ++i) {
      lower[dofs[i]] = larger(lower[dofs[i]], box[i]);
      upper[dofs[i]] = smaller(upper[dofs[i]], box[n + i]);
    }
  };
  for (const auto& limit : limits_) {
    const int n = limit->bounded();
    if (n > 0 && !limit->yields()) {
      limit->bounds(state, own, own + n);
      intersect(*limit, own);
    }
    own += 2 * n;
    if (limit->equalities() > 0) {
      limit->equality(state, eq_matrix, eq_vector);
      eq_matrix += limit->equalities() * nv;
      eq_vector += limit->equalities();
    }
    if (limit->inequalities() > 0) {
      const int n = limit->inequality(state, in_matrix, in_vector, labels_.data());
      for (int r = 0; r < n; ++r) in_labels[r] = first_label + labels_[r];
      in_matrix += n * nv, in_vector += n, in_labels += n;
      inequalities += n;
      first_label += limit->inequality_labels();
    }
  }
  record[l.in_count] = inequalities;
  own = record + l.own_bounds;
  for (const auto& limit : limits_) {  // the bounds that give way to the others'
    const int n = limit->bounded();
    if (n > 0 && limit->yields()) {
      limit->yielding_bounds(state, lower, upper, own, own + n);
      intersect(*limit, own);
    }
    own += 2 * n;
  }
}

// Fixed DOFs (lower == upper) are eliminated: x_fixed = lower, and the rest is solved with
// b − A_fixed x_fixed and v − M_fixed x_fixed as right-hand sides.
int Plan::solve_qp(double* record, const double* jacobian, const double* target,
                   const int* spans, int rows, const Tolerances& tolerances) {
  const Layout& l = layout_;
  const int nv = l.nv, neq = l.equalities;
  const int nin = static_cast<int>(record[l.in_count]);
  const double* lower = record + l.lower;
  const double* upper = record + l.upper;
  const double* eq = record + l.eq_matrix;
  const double* in = record + l.in_matrix;
  double* dq = record + l.dq;
  double* multipliers = record + l.multipliers;
  const double damping = record[l.damping];

  int n = 0;
  for (int j = 0; j < nv; ++j) {
    if (lower[j] != upper[j]) free_[n++] = j;
  }
  if (n == nv) {
    return solve_reduced(jacobian, target, spans, rows, lower, upper, eq, record + l.eq_vector,
                         neq, in, record + l.in_vector, nin, nv, damping, tolerances, dq,
                         multipliers);
  }
  mju_copy(dq, lower, nv);
  mju_zero(multipliers, nv + neq + nin);
  int exitflag = 1;
  if (n > 0) {
    // A_free, b − A_fixed x_fixed (and likewise for the rows)
    auto shift = [&](const double* matrix, const double* vector, int count, double* out_matrix,
                     double* out_vector) {
      for (int r = 0; r < count; ++r) {
        const double* line = matrix + r * nv;
        double fixed = 0.0;
        for (int j = 0; j < nv; ++j) {
          if (lower[j] == upper[j]) fixed += line[j] * dq[j];
        }
        out_vector[r] = vector[r] - fixed;
        for (int k = 0; k < n; ++k) out_matrix[r * n + k] = line[free_[k]];
      }
    };
    shift(jacobian, target, rows, free_jacobian_.data(), free_target_.data());
    shift(eq, record + l.eq_vector, neq, free_rows_.data(), free_vectors_.data());
    shift(in, record + l.in_vector, nin, free_rows_.data() + neq * n,
          free_vectors_.data() + neq);
    for (int k = 0; k < n; ++k) {
      free_lower_[k] = lower[free_[k]];
      free_upper_[k] = upper[free_[k]];
    }
    exitflag = solve_reduced(free_jacobian_.data(), free_target_.data(), nullptr, rows,
                             free_lower_.data(), free_upper_.data(), free_rows_.data(),
                             free_vectors_.data(), neq, free_rows_.data() + neq * n,
                             free_vectors_.data() + neq, nin, n, damping, tolerances, x_.data(),
                             lam_.data());
    if (exitflag < 1) return exitflag;
    for (int k = 0; k < n; ++k) {
      dq[free_[k]] = x_[k];
      multipliers[free_[k]] = lam_[k];
    }
    for (int r = 0; r < neq + nin; ++r) multipliers[nv + r] = lam_[n + r];
  }
  balance_bounds(record, jacobian, target, rows, false);
  return exitflag;
}

// A bound's multiplier balances the gradient at its DOF: −(AᵀA dq − Aᵀb + λ² dq + Mᵀ μ)_j.
void Plan::balance_bounds(double* record, const double* jacobian, const double* target, int rows,
                          bool every_dof) {
  const Layout& l = layout_;
  const int nv = l.nv, neq = l.equalities;
  const int nin = static_cast<int>(record[l.in_count]);
  const double* lower = record + l.lower;
  const double* upper = record + l.upper;
  const double* eq = record + l.eq_matrix;
  const double* in = record + l.in_matrix;
  const double* dq = record + l.dq;
  double* multipliers = record + l.multipliers;
  const double damping = record[l.damping];
  double* residual = residual_.data();
  for (int r = 0; r < rows; ++r) {
    const double* line = jacobian + r * nv;
    residual[r] = -target[r];
    for (int k = 0; k < nv; ++k) residual[r] += line[k] * dq[k];
  }
  for (int j = 0; j < nv; ++j) {
    if (!every_dof && lower[j] != upper[j]) continue;
    double gradient = damping * damping * dq[j];
    for (int r = 0; r < rows; ++r) gradient += jacobian[r * nv + j] * residual[r];
    for (int r = 0; r < neq; ++r) gradient += eq[r * nv + j] * multipliers[nv + r];
    for (int r = 0; r < nin; ++r) gradient += in[r * nv + j] * multipliers[nv + neq + r];
    multipliers[j] = -gradient;
  }
}

// H = AᵀA + λ²I, c = −Aᵀb; DAQP with lower ≤ x ≤ upper as simple bounds and the rows
// [M_eq; M_in] after them, conditioned where methods._verified conditions them, or its
// unconstrained optimum where that is DAQP's answer (unconstrained_optimum); x clipped into
// the bounds.
int Plan::solve_reduced(const double* jacobian, const double* target, const int* spans,
                        int rows, const double* lower, const double* upper, const double* equality,
                        const double* eq_vector, int neq, const double* inequality,
                        const double* in_vector, int nin, int n, double damping,
                        const Tolerances& tolerances, double* x, double* multipliers) {
  double* hessian = hessian_.data();
  double* linear = linear_.data();
  normal_equations(jacobian, target, spans, rows, n, hessian, linear);
  for (int j = 0; j < n; ++j) {
    hessian[j * n + j] += damping * damping;
    linear[j] = -linear[j];
  }

  const int constraints = neq + nin;
  const int m = n + constraints;
  for (int j = 0; j < n; ++j) {
    qp_upper_[j] = upper[j], qp_lower_[j] = lower[j], sense_[j] = 0;
  }
  if (neq > 0) mju_copy(matrix_.data(), equality, neq * n);
  if (nin > 0) mju_copy(matrix_.data() + neq * n, inequality, nin * n);
  for (int r = 0; r < neq; ++r) {
    qp_upper_[n + r] = qp_lower_[n + r] = eq_vector[r];
    sense_[n + r] = kDaqpEqual;
  }
  for (int r = 0; r < nin; ++r) {
    qp_upper_[n + neq + r] = in_vector[r];
    qp_lower_[n + neq + r] = -kInfinity;
    sense_[n + neq + r] = 0;
  }
  // As qp.driver._verified: the QP as it is where H's diagonal lies in kWellScaled, else
  // conditioned, in x = D⁻¹ dq; then dq = D x, and the multipliers σ/D (bounds), σ r (rows).
  bool well_scaled = true;
  for (int j = 0; j < n; ++j) {
    const double diagonal = hessian[j * n + j];
    well_scaled = well_scaled && kWellScaled[0] <= diagonal && diagonal <= kWellScaled[1];
  }
  double objective = 1.0;
  if (!well_scaled) {
    mirror(hessian, n);
    objective = condition(n, constraints, hessian, linear, matrix_.data(), qp_upper_.data(),
                          qp_lower_.data(), columns_.data(), row_scales_.data());
  }
  // min ½xᵀHx + cᵀx  s.t.  qp_lower ≤ [x; M x] ≤ qp_upper, the first n rows simple bounds
  int exitflag = DAQP_EXIT_OPTIMAL;
  if (neq == 0 && unconstrained_optimum(n, nin, x)) {
    std::fill(multipliers, multipliers + m, 0.0);
  } else {
    if (well_scaled) mirror(hessian, n);  // DAQP reads both triangles
    DAQPProblem problem{};
    problem.n = n, problem.m = m, problem.ms = n;
    problem.H = hessian, problem.f = linear;
    problem.A = constraints > 0 ? matrix_.data() : nullptr;
    problem.bupper = qp_upper_.data(), problem.blower = qp_lower_.data();
    problem.sense = sense_.data();
    DAQPSettings settings;
    daqp_default_settings(&settings);
    settings.primal_tol = tolerances.primal;
    settings.eta_prox = tolerances.prox_stationarity;
    DAQPResult result{x, multipliers, 0, 0, 0, 0, 0, 0, 0};
    {
      Arena::Scope scope(arena_);
      daqp_quadprog(&result, &problem, &settings);
    }
    exitflag = result.exitflag;
  }
  if (exitflag < 1) return exitflag;
  for (int j = 0; j < n; ++j) {
    if (!std::isfinite(x[j])) return kNonFinite - exitflag;
  }
  if (!well_scaled) {
    for (int j = 0; j < n; ++j) x[j] *= columns_[j], multipliers[j] *= objective / columns_[j];
    for (int r = 0; r < constraints; ++r) multipliers[n + r] *= row_scales_[r] * objective;
  }
  for (int j = 0; j < n; ++j) x[j] = smaller(larger(x[j], lower[j]), upper[j]);
  // Every row must hold (qpik.qp.verification's test): |m x − v| (equality), m x − v (inequality)
  // ≤ kFeasibilityTolerance max(1, |v|, Σ|m_j x_j|); else the step is unverified and Python
  // retries it.
  for (int r = 0; r < constraints; ++r) {
    const bool equal = r < neq;
    const double* line = equal ? equality + r * n : inequality + (r - neq) * n;
    const double v = equal ? eq_vector[r] : in_vector[r - neq];
    double value = 0.0, size = 0.0;
    for (int j = 0; j < n; ++j) value += line[j] * x[j], size += std::fabs(line[j] * x[j]);
    const double residual = equal ? std::fabs(value - v) : value - v;
    if (!(residual <= kFeasibilityTolerance * std::fmax(std::fmax(1.0, std::fabs(v)), size))) {
      return kUnverified;
    }
  }
  return exitflag;
}

// DAQP's first iterate, x = −H⁻¹c, by MuJoCo's Cholesky factorisation H = LLᵀ where that is
// DAQP's answer too, as qp.backends.daqp.unconstrained_optimum decides: H not diagonal to
// DAQP's zero_tol, each pivot p_j = L_jj² at least kUnconstrainedPivot and above it times the
// largest, n max p ≤ kUnconstrainedSpread min p, and x strictly inside the bounds and rows.
bool Plan::unconstrained_optimum(int n, int rows, double* x) {
  static_assert(kUnconstrainedPivot == 2 * DAQP_DEFAULT_ZERO_TOL);
  static_assert(kUnconstrainedSpread ==
                DAQP_HESSIAN_COND_EPS / (2 * DAQP_COND_DEFER_MARGIN * DBL_EPSILON));
  const double* hessian = hessian_.data();
  bool diagonal = true;
  for (int i = 0; i < n && diagonal; ++i) {
    for (int j = i + 1; j < n && diagonal; ++j) {
      diagonal = !(std::fabs(hessian[j * n + i]) > DAQP_DEFAULT_ZERO_TOL);
    }
  }
  if (diagonal) return false;
  double* factor = factor_.data();  // the lower triangles alone: mju_cholFactor reads no other
  for (int i = 0; i < n; ++i) mju_copy(factor + i * n, hessian + i * n, i + 1);
  if (mju_cholFactor(factor, n, kUnconstrainedPivot) < n) return false;
  double smallest = kInfinity, largest = 0.0;
  for (int j = 0; j < n; ++j) {
    const double pivot = factor[j * n + j] * factor[j * n + j];
    smallest = smaller(smallest, pivot), largest = larger(largest, pivot);
  }
  if (!(smallest > kUnconstrainedPivot * largest &&
        n * largest <= kUnconstrainedSpread * smallest)) {
    return false;
  }
  mju_cholSolve(x, factor, linear_.data(), n);
  for (int j = 0; j < n; ++j) {
    x[j] = -x[j];
    if (!(qp_lower_[j] < x[j] && x[j] < qp_upper_[j])) return false;
  }
  for (int r = 0; r < rows; ++r) {
    if (!(mju_dot(matrix_.data() + r * n, x, n) < qp_upper_[n + r])) return false;
  }
  return true;
}

// σ_min from the eigenvalues of the smaller Gram matrix (AAᵀ or AᵀA), by cyclic Jacobi.
double smallest_singular_value(const double* matrix, int k, int n, double* gram) {
  if (k == 0 || n == 0) return 0.0;
  const int size = std::min(k, n);
  if (k <= n) {
    mju_mulMatMatT(gram, matrix, matrix, k, n, k);
  } else {
    mju_mulMatTMat(gram, matrix, matrix, k, n, n);
  }
  for (int sweep = 0; sweep < 100; ++sweep) {
    double off = 0.0, scale = 0.0;
    for (int p = 0; p < size; ++p) {
      scale += gram[p * size + p] * gram[p * size + p];
      for (int q = p + 1; q < size; ++q) off += gram[p * size + q] * gram[p * size + q];
    }
    if (off <= 1e-30 * scale || off == 0.0) break;
    for (int p = 0; p < size; ++p) {
      for (int q = p + 1; q < size; ++q) {
        const double apq = gram[p * size + q];
        if (apq == 0.0) continue;
        const double theta = (gram[q * size + q] - gram[p * size + p]) / (2.0 * apq);
        const double t =
            std::copysign(1.0, theta) / (std::fabs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
        for (int r = 0; r < size; ++r) {  // columns p, q
          const double grp = gram[r * size + p], grq = gram[r * size + q];
          gram[r * size + p] = c * grp - s * grq;
          gram[r * size + q] = s * grp + c * grq;
        }
        for (int r = 0; r < size; ++r) {  // rows p, q
          const double gpr = gram[p * size + r], gqr = gram[q * size + r];
          gram[p * size + r] = c * gpr - s * gqr;
          gram[q * size + r] = s * gpr + c * gqr;
        }
      }
    }
  }
  double smallest = gram[0];
  for (int p = 1; p < size; ++p) smallest = std::min(smallest, gram[p * size + p]);
  return std::sqrt(std::max(smallest, 0.0));
}

}  // namespace qpik
