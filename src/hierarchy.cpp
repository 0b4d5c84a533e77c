// Strict task priorities: qpik.qp.hierarchy.strict_qp on the plan's QP, one DAQP solve per level.
//
// The top level is the QP with its own rows; level k solves for z in Δq = Δq_{k−1} + Z z, with
// Z an orthonormal basis of what the levels above leave free (Eigen's SVD, with the rank
// decisions of qpik.qp.hierarchy), the bounds becoming rows.
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core.h"

namespace qpik {

namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();
// A level's DAQP tolerances: a step's primal tolerance, and proximal iterations run to 1e-14.
constexpr Tolerances kLevelTolerances{kPrimalTolerance, kLevelProxStationarity};

// How many singular values (in decreasing order) exceed kRankTolerance × scale.
int rank_above(const Eigen::VectorXd& values, double scale) {
  int rank = 0;
  while (rank < values.size() && values(rank) > kRankTolerance * scale) ++rank;
  return rank;
}

}  // namespace

int Plan::solve_levels(double* record) {
  int rows = gather_levels(record, 0, 1);
  int exitflag =
      solve_qp(record, level_jacobian_.data(), level_target_.data(), nullptr, rows,
               kLevelTolerances);
  if (exitflag < 1) return exitflag;
  bool below_top = false;
  for (int k = 1; k < levels(); ++k) {
    const int size = free_basis(record, gather_levels(record, 0, k));
    if (size == 0) break;  // the levels above fix every DOF
    exitflag = solve_reduced_level(record, k, size);
    if (exitflag < 1) return exitflag;
    below_top = true;
  }
  if (!below_top) {  // the top level's step: its bounds' multipliers from its stationarity
    rows = gather_levels(record, 0, 1);
    balance_bounds(record, level_jacobian_.data(), level_target_.data(), rows, true);
  }
  return exitflag;
}

int Plan::gather_levels(const double* record, int first, int last) {
  const int nv = layout_.nv;
  const double* jacobian = record + layout_.jacobian;
  const double* target = record + layout_.target;
  int rows = 0;
  for (int k = first; k < last; ++k) {
    for (int row : level_rows_[k]) {
      mju_copy(level_jacobian_.data() + rows * nv, jacobian + row * nv, nv);
      level_target_[rows++] = target[row];
    }
  }
  return rows;
}

// Over the free DOFs (bounds that do not meet): the rows above, less their part along the
// limits' equality rows (which hold on their own), reduced by SVD to their rank (singular
// values above kRankTolerance times the largest of the rows as given); Z spans the rest.
int Plan::free_basis(const double* record, int rows) {
  const Layout& l = layout_;
  const int nv = l.nv, neq = l.equalities;
  const double* lower = record + l.lower;
  const double* upper = record + l.upper;
  int free = 0;
  for (int j = 0; j < nv; ++j) {
    if (lower[j] != upper[j]) free_[free++] = j;
  }
  if (free == 0) return 0;
  Eigen::MatrixXd above(rows, free);
  for (int r = 0; r < rows; ++r) {
    for (int k = 0; k < free; ++k) above(r, k) = level_jacobian_[r * nv + free_[k]];
  }
  // The largest singular value of the rows as given: from their own SVD below where no
  // equality rows change them.
  double scale = 0.0;
  if (neq > 0 && rows > 0) {
    scale = Eigen::JacobiSVD<Eigen::MatrixXd>(above).singularValues()(0);
    const double* eq = record + l.eq_matrix;
    Eigen::MatrixXd equality(neq, free);
    for (int r = 0; r < neq; ++r) {
      for (int k = 0; k < free; ++k) equality(r, k) = eq[r * nv + free_[k]];
    }
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(equality, Eigen::ComputeThinV);
    const int rank = rank_above(svd.singularValues(), svd.singularValues()(0));
    if (rank > 0) {
      const Eigen::MatrixXd limits = svd.matrixV().leftCols(rank);
      above -= (above * limits) * limits.transpose();
    }
  }
  Eigen::MatrixXd right = Eigen::MatrixXd::Identity(free, free);
  int held = 0;
  if (rows > 0) {
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(above, Eigen::ComputeFullV);
    if (neq == 0) scale = svd.singularValues()(0);
    held = rank_above(svd.singularValues(), scale);
    right = svd.matrixV();
  }
  const int size = free - held;
  std::fill(basis_.begin(), basis_.begin() + nv * size, 0.0);
  for (int k = 0; k < free; ++k) {
    for (int c = 0; c < size; ++c) basis_[free_[k] * size + c] = right(k, held + c);
  }
  return size;
}

// Cost ½‖A Z z − (b − A dq)‖² + ½λ²‖z + Zᵀdq‖²: the rows λI appended to A Z, no damping of
// its own. Rows: the limits' equality and inequality rows in z, then Z_j z ≤ upper_j − dq_j +
// kMargin and −Z_j z ≤ dq_j − lower_j + kMargin for the finite bounds of the DOFs with
// ‖Z_j‖ > kRankTolerance.
int Plan::solve_reduced_level(double* record, int level, int size) {
  const Layout& l = layout_;
  const int nv = l.nv, neq = l.equalities;
  const int nin = static_cast<int>(record[l.in_count]);
  const double* lower = record + l.lower;
  const double* upper = record + l.upper;
  const double damping = record[l.damping];
  const double* basis = basis_.data();
  double* dq = record + l.dq;
  double* multipliers = record + l.multipliers;

  const int rows = gather_levels(record, level, level + 1);
  double* jacobian = reduced_jacobian_.data();
  double* target = reduced_target_.data();
  mju_mulMatMat(jacobian, level_jacobian_.data(), basis, rows, nv, size);
  mju_zero(jacobian + rows * size, size * size);
  mju_mulMatTVec(target + rows, basis, dq, nv, size);
  for (int c = 0; c < size; ++c) {
    jacobian[(rows + c) * size + c] = damping;
    target[rows + c] *= -damping;
  }
  mju_mulMatVec(residual_.data(), level_jacobian_.data(), dq, rows, nv);
  for (int r = 0; r < rows; ++r) target[r] = level_target_[r] - residual_[r];

  // M Z and v − M dq for the limits' rows, the equality rows first.
  double* matrix = reduced_rows_.data();
  double* vector = reduced_vectors_.data();
  auto in_z = [&](const double* rows_in, const double* vectors_in, int count) {
    mju_mulMatMat(matrix, rows_in, basis, count, nv, size);
    for (int r = 0; r < count; ++r) vector[r] = vectors_in[r] - mju_dot(rows_in + r * nv, dq, nv);
    matrix += count * size, vector += count;
  };
  in_z(record + l.eq_matrix, record + l.eq_vector, neq);
  in_z(record + l.in_matrix, record + l.in_vector, nin);
  upper_dofs_.clear(), lower_dofs_.clear();
  for (int j = 0; j < nv; ++j) {
    if (!(mju_norm(basis + j * size, size) > kRankTolerance)) continue;
    if (std::isfinite(upper[j])) upper_dofs_.push_back(j);
    if (std::isfinite(lower[j])) lower_dofs_.push_back(j);
  }
  for (int j : upper_dofs_) {
    mju_copy(matrix, basis + j * size, size);
    *vector++ = (upper[j] - dq[j]) + kMargin;
    matrix += size;
  }
  for (int j : lower_dofs_) {
    mju_scl(matrix, basis + j * size, -1.0, size);
    *vector++ = (dq[j] - lower[j]) + kMargin;
    matrix += size;
  }
  const int bounds_up = static_cast<int>(upper_dofs_.size());
  const int rows_in = nin + bounds_up + static_cast<int>(lower_dofs_.size());
  double* z_lower = free_bounds_.data();
  double* z_upper = z_lower + nv;
  std::fill(z_lower, z_lower + size, -kInfinity);
  std::fill(z_upper, z_upper + size, kInfinity);
  const double* equality = reduced_rows_.data();
  const int exitflag = solve_reduced(
      jacobian, target, nullptr, rows + size, z_lower, z_upper, equality, reduced_vectors_.data(),
      neq, equality + neq * size, reduced_vectors_.data() + neq, rows_in, size, 0.0,
      kLevelTolerances, z_.data(), lam_.data());
  if (exitflag < 1) return exitflag;

  // Δq = clip(dq + Z z); the rows' multipliers, and the bounds' from their rows' (a fixed
  // DOF's balances the level's gradient there).
  for (int j = 0; j < nv; ++j) {
    const double moved = dq[j] + mju_dot(basis + j * size, z_.data(), size);
    dq[j] = std::fmin(std::fmax(moved, lower[j]), upper[j]);
  }
  const double* row_multipliers = lam_.data() + size;
  mju_copy(multipliers + nv, row_multipliers, neq + nin);
  mju_zero(multipliers, nv);
  for (int i = 0; i < bounds_up; ++i) multipliers[upper_dofs_[i]] += row_multipliers[neq + nin + i];
  for (std::size_t i = 0; i < lower_dofs_.size(); ++i) {
    multipliers[lower_dofs_[i]] -= row_multipliers[neq + nin + bounds_up + i];
  }
  balance_bounds(record, level_jacobian_.data(), level_target_.data(), rows, false);
  return exitflag;
}

}  // namespace qpik
