#include "aeroasis/planning/route_optimizer.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <numeric>

namespace aeroasis {
namespace {

// The search decides feasibility with half the evaluator's slack, so rounding differences between
// the incremental checks here and EvaluateRoute's plain forward pass can never make a plan that
// passed here fail there.
constexpr double kTol = 0.5 * kRouteTolerance;
constexpr double kInf = std::numeric_limits<double>::infinity();
// Smallest cost an insertion is charged, so a free insertion ranks by value instead of dividing by
// zero.
constexpr double kMinCost = 1e-9;
constexpr double kValueEps = 1e-9;

// xoshiro256** seeded through splitmix64: the same stream on every platform and standard library,
// which std:: distributions do not promise.
class FastRng {
 public:
  explicit FastRng(std::uint64_t seed) {
    for (std::uint64_t& s : s_) {
      seed += 0x9e3779b97f4a7c15ULL;
      std::uint64_t z = seed;
      z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
      z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
      s = z ^ (z >> 31);
    }
  }
  std::uint64_t Next() {
    const std::uint64_t result = Rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = Rotl(s_[3], 45);
    return result;
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  // Uniform in [0, n), n > 0.
  int Below(int n) {
    assert(n > 0);
    return static_cast<int>(((Next() >> 32) * static_cast<std::uint64_t>(n)) >> 32);
  }

 private:
  static std::uint64_t Rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4];
};

// The node attributes in flat arrays, with the depots' ignored fields neutralized, so the hot
// loops read contiguous memory and never branch on "is this a depot".
struct Model {
  int n = 0;
  std::vector<double> open, close, svc, value, service_energy, storage;
  // The problem's own matrices, [from * n + to], read in place: copying n^2 doubles on every
  // call would cost more than a whole re-plan of a 1000-goal problem.
  const double* t = nullptr;
  const double* e = nullptr;  // travel energy; null when travel uses none
  double start_time = 0;
  double energy_budget = kInf;
  double storage_budget = kInf;
  // Weights that turn time, energy and storage into one dimensionless cost: each resource counts
  // as its share of the budget, so the scarcest resource dominates an insertion's cost.
  double time_weight = 1;
  double energy_weight = 0;
  double storage_weight = 0;
  std::vector<int> prefix;
  std::vector<int> free_goals;  // goals outside the fixed prefix

  bool has_energy() const { return e != nullptr; }
  double T(int a, int b) const {
    return t[static_cast<std::size_t>(a) * static_cast<std::size_t>(n) +
             static_cast<std::size_t>(b)];
  }
  double E(int a, int b) const {
    return e == nullptr ? 0.0
                        : e[static_cast<std::size_t>(a) * static_cast<std::size_t>(n) +
                            static_cast<std::size_t>(b)];
  }
  double Cost(double dt, double de, double ds) const {
    return dt * time_weight + de * energy_weight + ds * storage_weight;
  }
};

Model BuildModel(const RouteProblem& p) {
  Model m;
  m.n = p.size();
  const auto n = static_cast<std::size_t>(m.n);
  m.open.resize(n);
  m.close.resize(n);
  m.svc.resize(n);
  m.value.resize(n);
  m.service_energy.resize(n);
  m.storage.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const RouteNode& node = p.nodes[i];
    const bool depot = i < static_cast<std::size_t>(kRouteFirstGoalNode);
    m.open[i] = depot ? -kInf : node.window_open_s;
    m.close[i] = depot ? kInf : node.window_close_s;
    m.svc[i] = depot ? 0.0 : node.service_s;
    m.value[i] = depot ? 0.0 : node.value;
    m.service_energy[i] = depot ? 0.0 : node.service_energy_wh;
    m.storage[i] = depot ? 0.0 : node.storage_bytes;
  }
  m.close[kRouteEndNode] = p.deadline_s();
  m.t = p.travel_s.data();
  const bool any_energy = std::any_of(p.travel_energy_wh.begin(), p.travel_energy_wh.end(),
                                      [](double x) { return x != 0; });
  if (any_energy) m.e = p.travel_energy_wh.data();
  m.start_time = p.start_time_s;
  m.energy_budget = p.energy_budget_wh;
  m.storage_budget = p.storage_budget_bytes;

  // The horizon the route can use; without a deadline the latest window close bounds it, and with
  // neither, time is not scarce and only sets the scale of the tie-breaking travel cost.
  double horizon = p.deadline_s() - p.start_time_s;
  if (!std::isfinite(horizon)) {
    double latest = -kInf;
    for (std::size_t i = kRouteFirstGoalNode; i < n; ++i) {
      if (std::isfinite(m.close[i])) latest = std::max(latest, m.close[i] + m.svc[i]);
    }
    horizon = latest - p.start_time_s;
  }
  if (!std::isfinite(horizon) || horizon <= 0) {
    const double total = std::accumulate(p.travel_s.begin(), p.travel_s.end(), 0.0);
    horizon = total > 0 ? total / static_cast<double>(n) : 1.0;
  }
  m.time_weight = 1.0 / horizon;
  if (std::isfinite(m.energy_budget)) m.energy_weight = 1.0 / std::max(m.energy_budget, 1e-12);
  if (std::isfinite(m.storage_budget)) m.storage_weight = 1.0 / std::max(m.storage_budget, 1e-12);

  m.prefix = p.fixed_prefix;
  std::vector<bool> in_prefix(n, false);
  for (int v : m.prefix) in_prefix[static_cast<std::size_t>(v)] = true;
  for (int v = kRouteFirstGoalNode; v < m.n; ++v) {
    if (!in_prefix[static_cast<std::size_t>(v)]) m.free_goals.push_back(v);
  }
  return m;
}

// A route with the quantities that make moves checkable in O(1) or O(changed span): the latest
// service start at each position that keeps everything after it feasible (the "max shift" idea of
// Vansteenwegen et al. 2009, kept as an absolute time so waiting needs no separate bookkeeping),
// and prefix sums of travel in both directions for O(1) reversal costs on asymmetric matrices.
struct Route {
  std::vector<int> seq;               // depots included: seq.front() = start, seq.back() = end
  std::vector<double> arr;            // arrival at seq[i]
  std::vector<double> st;             // service start at seq[i] (the start depot: departure)
  std::vector<double> lat;            // latest service start at seq[i] keeping the rest feasible
  std::vector<double> cum_t, rcum_t;  // sum of T(seq[k], seq[k+1]) (and T(seq[k+1], seq[k])), k < i
  std::vector<double> cum_e, rcum_e;  // the same for travel energy
  std::vector<int> pos;               // node -> position in seq, -1 when not visited
  double value = 0;
  double travel = 0;
  double energy = 0;
  double storage = 0;
  bool feasible = true;
  // Position of the first broken constraint when infeasible (the end depot for the deadline and
  // for storage, which no position localizes), and which kind it is.
  int violation = -1;
  enum class Violation { kNone, kTime, kEnergy, kStorage } violation_kind = Violation::kNone;

  int size() const { return static_cast<int>(seq.size()); }
};

double RouteCost(const Model& m, const Route& r) { return m.Cost(r.travel, r.energy, 0); }

// True when `a` is a better plan than `b`: more value, then less travel and energy.
bool Better(const Model& m, const Route& a, const Route& b) {
  if (a.value > b.value + kValueEps) return true;
  if (a.value < b.value - kValueEps) return false;
  return RouteCost(m, a) < RouteCost(m, b) - 1e-12;
}

void Recompute(const Model& m, Route& r) {
  const int len = r.size();
  const auto ulen = static_cast<std::size_t>(len);
  r.arr.resize(ulen);
  r.st.resize(ulen);
  r.lat.resize(ulen);
  r.cum_t.resize(ulen);
  r.rcum_t.resize(ulen);
  const bool has_e = m.has_energy();
  if (has_e) {
    r.cum_e.resize(ulen);
    r.rcum_e.resize(ulen);
  }
  r.arr[0] = r.st[0] = m.start_time;
  r.cum_t[0] = r.rcum_t[0] = 0;
  if (has_e) r.cum_e[0] = r.rcum_e[0] = 0;
  r.value = r.energy = r.storage = 0;
  r.feasible = true;
  r.violation = -1;
  r.violation_kind = Route::Violation::kNone;
  r.pos[static_cast<std::size_t>(r.seq[0])] = 0;
  for (int i = 1; i < len; ++i) {
    const int a = r.seq[static_cast<std::size_t>(i - 1)];
    const int b = r.seq[static_cast<std::size_t>(i)];
    const auto ui = static_cast<std::size_t>(i);
    const double leg = m.T(a, b);
    r.cum_t[ui] = r.cum_t[ui - 1] + leg;
    r.rcum_t[ui] = r.rcum_t[ui - 1] + m.T(b, a);
    if (has_e) {
      r.cum_e[ui] = r.cum_e[ui - 1] + m.E(a, b);
      r.rcum_e[ui] = r.rcum_e[ui - 1] + m.E(b, a);
    }
    r.arr[ui] = r.st[ui - 1] + m.svc[static_cast<std::size_t>(a)] + leg;
    r.st[ui] = std::max(r.arr[ui], m.open[static_cast<std::size_t>(b)]);
    r.energy += m.E(a, b) + m.service_energy[static_cast<std::size_t>(b)];
    r.storage += m.storage[static_cast<std::size_t>(b)];
    r.value += m.value[static_cast<std::size_t>(b)];
    r.pos[static_cast<std::size_t>(b)] = i;
    if (r.feasible && r.st[ui] > m.close[static_cast<std::size_t>(b)] + kTol) {
      r.feasible = false;
      r.violation = i;
      r.violation_kind = Route::Violation::kTime;
    }
    if (r.feasible && r.energy > m.energy_budget + kTol) {
      r.feasible = false;
      r.violation = i;
      r.violation_kind = Route::Violation::kEnergy;
    }
  }
  r.travel = r.cum_t[ulen - 1];
  if (r.feasible && r.storage > m.storage_budget + kTol) {
    r.feasible = false;
    r.violation = len - 1;
    r.violation_kind = Route::Violation::kStorage;
  }
  r.lat[ulen - 1] = m.close[static_cast<std::size_t>(r.seq[ulen - 1])];
  for (int i = len - 2; i >= 0; --i) {
    const auto ui = static_cast<std::size_t>(i);
    const int a = r.seq[ui];
    r.lat[ui] =
        std::min(m.close[static_cast<std::size_t>(a)],
                 r.lat[ui + 1] - m.T(a, r.seq[ui + 1]) - m.svc[static_cast<std::size_t>(a)]);
  }
}

Route MakeRoute(const Model& m, const std::vector<int>& goals) {
  Route r;
  r.pos.assign(static_cast<std::size_t>(m.n), -1);
  r.seq.reserve(goals.size() + 2);
  r.seq.push_back(kRouteStartNode);
  r.seq.insert(r.seq.end(), goals.begin(), goals.end());
  r.seq.push_back(kRouteEndNode);
  Recompute(m, r);
  return r;
}

struct Insertion {
  int gap = -1;  // insert after this position
  double cost = kInf;
};

// Cheapest feasible insertion of goal j into the free part of the route (after position
// `first_gap`), in O(route length) with O(1) work per gap.
Insertion BestInsertion(const Model& m, const Route& r, int j, int first_gap) {
  Insertion best;
  const auto uj = static_cast<std::size_t>(j);
  const double* from_j = m.t + uj * static_cast<std::size_t>(m.n);  // T(j, b) for all b
  const double open_j = m.open[uj];
  const double close_j = m.close[uj] + kTol;
  const double svc_j = m.svc[uj];
  const bool has_e = m.has_energy();
  const double energy_room = m.energy_budget + kTol - r.energy - m.service_energy[uj];
  if (energy_room < 0 && !has_e) return best;
  if (r.storage + m.storage[uj] > m.storage_budget + kTol) return best;
  const double storage_cost = m.storage[uj] * m.storage_weight;
  const int len = r.size();
  for (int p = first_gap; p < len - 1; ++p) {
    const auto up = static_cast<std::size_t>(p);
    const int a = r.seq[up];
    const int b = r.seq[up + 1];
    const double departure = r.st[up] + m.svc[static_cast<std::size_t>(a)];
    if (departure > close_j) break;  // departures only get later along the route
    const double arr_j = departure + m.T(a, j);
    if (arr_j > close_j) continue;
    const double arr_b = std::max(arr_j, open_j) + svc_j + from_j[b];
    if (arr_b > r.lat[up + 1] + kTol) continue;
    double de = 0;
    if (has_e) {
      de = m.E(a, j) + m.E(j, b) - m.E(a, b);
      if (de > energy_room) continue;
    }
    const double shift = arr_b - r.arr[up + 1];
    const double cost = std::max(shift, 0.0) * m.time_weight +
                        std::max(de + m.service_energy[uj], 0.0) * m.energy_weight + storage_cost;
    if (cost < best.cost) {
      best.cost = cost;
      best.gap = p;
    }
  }
  return best;
}

// Cost of inserting goal j after position p, or +inf when that breaks a constraint. The same test
// as one step of BestInsertion.
double GapCost(const Model& m, const Route& r, int j, int p) {
  const auto uj = static_cast<std::size_t>(j);
  const auto up = static_cast<std::size_t>(p);
  if (r.storage + m.storage[uj] > m.storage_budget + kTol) return kInf;
  const int a = r.seq[up];
  const int b = r.seq[up + 1];
  const double arr_j = r.st[up] + m.svc[static_cast<std::size_t>(a)] + m.T(a, j);
  if (arr_j > m.close[uj] + kTol) return kInf;
  const double arr_b = std::max(arr_j, m.open[uj]) + m.svc[uj] + m.T(j, b);
  if (arr_b > r.lat[up + 1] + kTol) return kInf;
  const double de = m.E(a, j) + m.E(j, b) - m.E(a, b) + m.service_energy[uj];
  if (r.energy + de > m.energy_budget + kTol) return kInf;
  const double shift = arr_b - r.arr[up + 1];
  return std::max(shift, 0.0) * m.time_weight + std::max(de, 0.0) * m.energy_weight +
         m.storage[uj] * m.storage_weight;
}

void InsertAt(const Model& m, Route& r, int j, int gap) {
  r.seq.insert(r.seq.begin() + gap + 1, j);
  Recompute(m, r);
}

void RemovePositions(const Model& m, Route& r, std::vector<int>& positions) {
  std::sort(positions.begin(), positions.end());
  positions.erase(std::unique(positions.begin(), positions.end()), positions.end());
  std::size_t w = 0;
  std::size_t k = 0;
  for (std::size_t i = 0; i < r.seq.size(); ++i) {
    if (k < positions.size() && static_cast<std::size_t>(positions[k]) == i) {
      r.pos[static_cast<std::size_t>(r.seq[i])] = -1;
      ++k;
      continue;
    }
    r.seq[w++] = r.seq[i];
  }
  r.seq.resize(w);
  Recompute(m, r);
}

// Value lost per unit of resource freed by removing the visit at `p` (lower = shed first).
double RemovalRatio(const Model& m, const Route& r, int p) {
  const auto up = static_cast<std::size_t>(p);
  const int a = r.seq[up - 1];
  const int v = r.seq[up];
  const int b = r.seq[up + 1];
  const auto uv = static_cast<std::size_t>(v);
  const double dt = m.T(a, v) + m.svc[uv] + m.T(v, b) - m.T(a, b);
  const double de = m.E(a, v) + m.service_energy[uv] + m.E(v, b) - m.E(a, b);
  const double saving = std::max(m.Cost(dt, de, m.storage[uv]), kMinCost);
  return m.value[uv] / saving;
}

// How much removing the visit at q (q < f) brings the service start at position f forward: the
// saved time shrinks wherever the vehicle would have waited anyway, so a forward pass from q
// measures what actually reaches f (stopping as soon as nothing is left).
double StartReductionAt(const Model& m, const Route& r, int q, int f) {
  int prev = r.seq[static_cast<std::size_t>(q - 1)];
  double t = r.st[static_cast<std::size_t>(q - 1)] + m.svc[static_cast<std::size_t>(prev)];
  for (int p = q + 1; p <= f; ++p) {
    const auto up = static_cast<std::size_t>(p);
    const int v = r.seq[up];
    const double s = std::max(t + m.T(prev, v), m.open[static_cast<std::size_t>(v)]);
    const double reduction = r.st[up] - s;
    if (reduction <= 1e-12) return 0;
    if (p == f) return reduction;
    t = s + m.svc[static_cast<std::size_t>(v)];
    prev = v;
  }
  return 0;
}

// The spatial-coverage contribution of the visit at `p`: the travel time to the nearest other goal
// of the route (either way). A goal next to another adds little new ground to the plan.
double CoverageContribution(const Model& m, const Route& r, int p) {
  const int v = r.seq[static_cast<std::size_t>(p)];
  double nearest = kInf;
  for (int q = 1; q + 1 < r.size(); ++q) {
    if (q == p) continue;
    const int u = r.seq[static_cast<std::size_t>(q)];
    nearest = std::min({nearest, m.T(v, u), m.T(u, v)});
  }
  return nearest;
}

// Sheds free goals until the route is feasible. Each step targets the first broken constraint and
// removes the goal with the lowest value per unit of that constraint's excess it actually removes
// (a goal that fixes it all counts the excess, not more), so a headwind that makes one window
// unreachable sheds one cheap goal before it, not a string of goals whose saved time would be lost
// in waiting. Among goals of equal value per excess, the one with the smallest spatial-coverage
// contribution goes first, then the one that removes more. Returns false when only the prefix is
// left and it is still infeasible.
bool MakeFeasible(const Model& m, Route& r, int prefix_len, std::vector<int>* shed) {
  std::vector<int> one(1);
  while (!r.feasible) {
    const int f = r.violation;
    const int len = r.size();
    const int fv = r.seq[static_cast<std::size_t>(f)];
    double excess = 0;
    switch (r.violation_kind) {
      case Route::Violation::kTime:
        excess = r.st[static_cast<std::size_t>(f)] - m.close[static_cast<std::size_t>(fv)];
        break;
      case Route::Violation::kEnergy:
        excess = r.energy - m.energy_budget;
        break;
      case Route::Violation::kStorage:
        excess = r.storage - m.storage_budget;
        break;
      case Route::Violation::kNone:
        assert(false);
        break;
    }
    excess = std::max(excess, kMinCost);
    // A goal after the first violation cannot repair it: removing it changes nothing before.
    const int last = std::min(f, len - 2);
    int worst = -1;
    double worst_ratio = kInf;
    double worst_useful = 0;
    for (int q = prefix_len + 1; q <= last; ++q) {
      const auto uq = static_cast<std::size_t>(q);
      const int v = r.seq[uq];
      const auto uv = static_cast<std::size_t>(v);
      double useful = 0;
      if (q == f) {
        useful = excess;  // the goal whose window is missed, or the one over the budget
      } else if (r.violation_kind == Route::Violation::kTime) {
        useful = StartReductionAt(m, r, q, f);
      } else if (r.violation_kind == Route::Violation::kEnergy) {
        const int a = r.seq[uq - 1];
        const int b = r.seq[uq + 1];
        useful = m.E(a, v) + m.service_energy[uv] + m.E(v, b) - m.E(a, b);
      } else {
        useful = m.storage[uv];
      }
      if (useful <= 0) continue;
      useful = std::min(useful, excess);
      const double ratio = m.value[uv] / useful;
      bool take = ratio < worst_ratio - 1e-12;
      if (!take && worst >= 0 && ratio <= worst_ratio + 1e-12) {
        const double coverage = CoverageContribution(m, r, q);
        const double worst_coverage = CoverageContribution(m, r, worst);
        take = coverage < worst_coverage - 1e-9 ||
               (coverage <= worst_coverage + 1e-9 && useful > worst_useful);
      }
      if (take) {
        worst_ratio = ratio;
        worst_useful = useful;
        worst = q;
      }
    }
    if (worst < 0) {
      // Nothing before the violation helps on its own (all savings absorbed by waiting): fall
      // back to the lowest value per freed resource, which still terminates.
      for (int q = prefix_len + 1; q <= last; ++q) {
        const double ratio = RemovalRatio(m, r, q);
        if (ratio < worst_ratio) {
          worst_ratio = ratio;
          worst = q;
        }
      }
    }
    if (worst < 0) return false;
    if (shed != nullptr) shed->push_back(r.seq[static_cast<std::size_t>(worst)]);
    one[0] = worst;
    RemovePositions(m, r, one);
  }
  return true;
}

// Forward pass over `count` new nodes placed between positions `before` and `after` of the route
// (the nodes in between are replaced): true when they and everything after stay feasible.
bool SpanFeasible(const Model& m, const Route& r, int before, const int* nodes, int count,
                  int after) {
  int prev = r.seq[static_cast<std::size_t>(before)];
  double t = r.st[static_cast<std::size_t>(before)] + m.svc[static_cast<std::size_t>(prev)];
  for (int k = 0; k < count; ++k) {
    const int v = nodes[k];
    const auto uv = static_cast<std::size_t>(v);
    const double s = std::max(t + m.T(prev, v), m.open[uv]);
    if (s > m.close[uv] + kTol) return false;
    t = s + m.svc[uv];
    prev = v;
  }
  return t + m.T(prev, r.seq[static_cast<std::size_t>(after)]) <=
         r.lat[static_cast<std::size_t>(after)] + kTol;
}

class Search {
 public:
  using Clock = std::chrono::steady_clock;

  // `deadline`: the construction and local-search loops stop (keeping a feasible route) once it
  // has passed; it is the caller's time limit, so a run that finishes in time never reads it.
  Search(const Model& m, const RouteOptimizerOptions& o, Clock::time_point deadline)
      : m_(m), rng_(o.seed), deadline_(deadline) {
    prefix_len_ = static_cast<int>(m.prefix.size());
    scratch_.reserve(static_cast<std::size_t>(m.n));
    BuildNeighbors(o.neighbor_count);
    dirty_.assign(static_cast<std::size_t>(m.n), 0);
  }

  void Mark(int v) {
    if (v < kRouteFirstGoalNode || dirty_[static_cast<std::size_t>(v)] != 0) return;
    dirty_[static_cast<std::size_t>(v)] = 1;
    queue_.push_back(v);
  }

  int prefix_len() const { return prefix_len_; }

  bool Expired() const { return Clock::now() >= deadline_; }

  // Greedy insertion by value^alpha / cost, each score perturbed by up to +-noise, until no
  // unvisited goal fits. Each candidate's cheapest gap is cached: after an insertion only the
  // cached gap and the two new gaps beside the inserted goal are re-checked, and a full scan runs
  // only when the cached gap stopped fitting. That keeps a step at O(candidates) instead of
  // O(candidates x route length), which is what makes 1000-goal re-planning fast.
  void Repair(Route& r, double alpha, double noise) {
    cand_.clear();
    pow_value_.resize(static_cast<std::size_t>(m_.n));
    cache_.resize(static_cast<std::size_t>(m_.n));
    std::size_t scanned = 0;
    for (int v : m_.free_goals) {
      if (r.pos[static_cast<std::size_t>(v)] >= 0) continue;
      if (++scanned % 256 == 0 && Expired()) break;
      const Insertion ins = BestInsertion(m_, r, v, prefix_len_);
      if (ins.gap < 0) continue;
      cand_.push_back(v);
      cache_[static_cast<std::size_t>(v)] = ins;
      const double val = m_.value[static_cast<std::size_t>(v)];
      pow_value_[static_cast<std::size_t>(v)] =
          alpha == 1.0 ? val : (alpha == 2.0 ? val * val : std::pow(val, alpha));
    }
    while (!cand_.empty() && !Expired()) {
      double best_score = -kInf;
      std::size_t best_k = 0;
      for (std::size_t k = 0; k < cand_.size(); ++k) {
        const auto uv = static_cast<std::size_t>(cand_[k]);
        double score = pow_value_[uv] / (cache_[uv].cost + kMinCost);
        if (noise > 0) score *= 1.0 + noise * (2.0 * rng_.Uniform() - 1.0);
        if (score > best_score) {
          best_score = score;
          best_k = k;
        }
      }
      const int node = cand_[best_k];
      const int gap = cache_[static_cast<std::size_t>(node)].gap;
      cand_[best_k] = cand_.back();
      cand_.pop_back();
      InsertAt(m_, r, node, gap);
      MarkAround(r, gap + 1);
      std::size_t k = 0;
      while (k < cand_.size()) {
        const int v = cand_[k];
        Insertion& c = cache_[static_cast<std::size_t>(v)];
        Insertion updated;
        if (c.gap != gap) {
          const int old_gap = c.gap > gap ? c.gap + 1 : c.gap;
          const double kept = GapCost(m_, r, v, old_gap);
          if (kept < kInf) updated = {old_gap, kept};
          for (int g = gap; g <= gap + 1; ++g) {
            const double fresh = GapCost(m_, r, v, g);
            if (fresh < updated.cost) updated = {g, fresh};
          }
        }
        if (updated.gap < 0) updated = BestInsertion(m_, r, v, prefix_len_);
        if (updated.gap < 0) {
          // Insertions only use up time and budget, so a goal that fits nowhere now will not fit
          // later in this repair (up to triangle-inequality violations, which the next
          // iteration's repair retries).
          cand_[k] = cand_.back();
          cand_.pop_back();
          continue;
        }
        c = updated;
        ++k;
      }
    }
  }

  // Travel-reducing local search (2-opt, or-opt of 1..3 visits, swap) with first improvement over
  // the free part of the route; value is unchanged. Only moves around "dirty" goals are tried (a
  // goal is dirty when an arc at it changed: don't-look bits), so after a destroy-and-repair the
  // work follows the size of the change, not the length of the route. `all` marks every visit.
  void ImproveTravel(Route& r, bool all) {
    if (all) {
      for (int i = prefix_len_ + 1; i <= r.size() - 2; ++i)
        Mark(r.seq[static_cast<std::size_t>(i)]);
    }
    // Every applied move strictly cuts the cost, so this only guards against pathological inputs.
    int budget = 20 * r.size() + 100;
    while (!queue_.empty() && budget > 0 && !Expired()) {
      const int v = queue_.back();
      queue_.pop_back();
      dirty_[static_cast<std::size_t>(v)] = 0;
      const int q = r.pos[static_cast<std::size_t>(v)];
      if (q <= prefix_len_ || q >= r.size() - 1) continue;
      touched_.clear();
      if (TwoOptAt(r, q) || OrOptAt(r, q) || SwapAt(r, q)) {
        --budget;
        Mark(v);
        for (int t : touched_) {
          for (int d = -1; d <= 1; ++d) {
            const int p = t + d;
            if (p > prefix_len_ && p < r.size() - 1) Mark(r.seq[static_cast<std::size_t>(p)]);
          }
        }
      }
    }
    ClearMarks();
  }

  // Marks the goals next to the given route positions as changed (before a removal, or after an
  // insertion), for the next ImproveTravel.
  void MarkAround(const Route& r, int p) {
    for (int d = -1; d <= 1; ++d) {
      const int q = p + d;
      if (q > prefix_len_ && q < r.size() - 1) Mark(r.seq[static_cast<std::size_t>(q)]);
    }
  }

  void ClearMarks() {
    for (int v : queue_) dirty_[static_cast<std::size_t>(v)] = 0;
    queue_.clear();
  }

  // Swap-in/out: put an unvisited goal in the place of a visited one of lower value (or of equal
  // value when the route gets cheaper), when the substitution keeps everything feasible; O(1) per
  // pair with the latest-start times. Returns whether anything changed.
  bool Replace(Route& r) {
    bool changed = false;
    const int first = prefix_len_ + 1;
    const bool has_e = m_.has_energy();
    for (int u : m_.free_goals) {
      const auto uu = static_cast<std::size_t>(u);
      if (r.pos[uu] >= 0) continue;
      if (Expired()) break;
      const double value_u = m_.value[uu];
      int best_q = -1;
      double best_gain = 0;
      double best_cost = 0;
      for (int q = first; q <= r.size() - 2; ++q) {
        const auto uq = static_cast<std::size_t>(q);
        const int v = r.seq[uq];
        const auto uv = static_cast<std::size_t>(v);
        const double gain = value_u - m_.value[uv];
        if (gain < best_gain - kValueEps || gain < -kValueEps) continue;
        if (r.storage - m_.storage[uv] + m_.storage[uu] > m_.storage_budget + kTol) continue;
        const int a = r.seq[uq - 1];
        const int b = r.seq[uq + 1];
        const double arr_u = r.st[uq - 1] + m_.svc[static_cast<std::size_t>(a)] + m_.T(a, u);
        if (arr_u > m_.close[uu] + kTol) continue;
        const double arr_b = std::max(arr_u, m_.open[uu]) + m_.svc[uu] + m_.T(u, b);
        if (arr_b > r.lat[uq + 1] + kTol) continue;
        const double de = has_e ? m_.E(a, u) + m_.E(u, b) - m_.E(a, v) - m_.E(v, b) +
                                      m_.service_energy[uu] - m_.service_energy[uv]
                                : 0.0;
        if (r.energy + de > m_.energy_budget + kTol) continue;
        const double dt = m_.T(a, u) + m_.T(u, b) - m_.T(a, v) - m_.T(v, b);
        const double cost = m_.Cost(dt, de, 0);
        if (gain <= kValueEps && cost >= -1e-10) continue;  // equal value: only if cheaper
        if (best_q < 0 || gain > best_gain + kValueEps ||
            (gain > best_gain - kValueEps && cost < best_cost)) {
          best_q = q;
          best_gain = gain;
          best_cost = cost;
        }
      }
      if (best_q < 0) continue;
      r.pos[static_cast<std::size_t>(r.seq[static_cast<std::size_t>(best_q)])] = -1;
      r.seq[static_cast<std::size_t>(best_q)] = u;
      Recompute(m_, r);
      MarkAround(r, best_q);
      changed = true;
    }
    return changed;
  }

  // Removes k free visits with one of the destroy operators.
  void Destroy(Route& r, int k) {
    ClearMarks();  // marks left by the last repair belong to another candidate
    const int first = prefix_len_ + 1;
    const int last = r.size() - 2;
    const int free_count = last - first + 1;
    if (free_count <= 0) return;
    k = std::min(k, free_count);
    removal_.clear();
    const int op = rng_.Below(4);
    if (op == 0) {  // random visits
      for (int i = 0; i < k; ++i) removal_.push_back(first + rng_.Below(free_count));
    } else if (op == 1) {  // a segment of consecutive visits: frees a stretch of the timeline
      const int start = first + rng_.Below(free_count - k + 1);
      for (int i = 0; i < k; ++i) removal_.push_back(start + i);
    } else if (op == 2) {  // worst value per cost, randomized
      ranked_.clear();
      for (int p = first; p <= last; ++p) ranked_.push_back({RemovalRatio(m_, r, p), p});
      std::sort(ranked_.begin(), ranked_.end());
      for (int i = 0; i < k; ++i) {
        const double u = rng_.Uniform();
        const auto idx = static_cast<std::size_t>(u * u * u * static_cast<double>(ranked_.size()));
        removal_.push_back(ranked_[std::min(idx, ranked_.size() - 1)].second);
      }
    } else {  // related: a visit and its nearest neighbours, so a region can be re-routed
      const int seed_node = r.seq[static_cast<std::size_t>(first + rng_.Below(free_count))];
      ranked_.clear();
      for (int p = first; p <= last; ++p) {
        const int v = r.seq[static_cast<std::size_t>(p)];
        ranked_.push_back({m_.T(seed_node, v) + m_.T(v, seed_node), p});
      }
      std::nth_element(ranked_.begin(), ranked_.begin() + (k - 1), ranked_.end());
      for (int i = 0; i < k; ++i) removal_.push_back(ranked_[static_cast<std::size_t>(i)].second);
    }
    for (int p : removal_) MarkAround(r, p);
    RemovePositions(m_, r, removal_);
  }

  double Uniform() { return rng_.Uniform(); }
  int Below(int n) { return rng_.Below(n); }

 private:
  // 2-opt moves that remove an arc at the visit in position q (reverse seq[i..j] with i = q or
  // j = q) and create an arc from a goal to one of its nearest neighbours.
  bool TwoOptAt(Route& r, int q) {
    const int last = r.size() - 2;
    const int first = prefix_len_ + 1;
    const int before = r.seq[static_cast<std::size_t>(q - 1)];
    const int at = r.seq[static_cast<std::size_t>(q)];
    const int after = r.seq[static_cast<std::size_t>(q + 1)];
    for (int v : Neighbors(before)) {  // new arc before -> seq[j], i = q
      const int j = r.pos[static_cast<std::size_t>(v)];
      if (j > q && j <= last && TryReverse(r, q, j)) return true;
    }
    for (int v : Neighbors(at)) {
      const int pv = r.pos[static_cast<std::size_t>(v)];
      if (pv < 0) continue;
      if (pv - 1 > q && pv - 1 <= last && TryReverse(r, q, pv - 1)) return true;   // at -> seq[j+1]
      if (pv + 1 < q && pv + 1 >= first && TryReverse(r, pv + 1, q)) return true;  // seq[i-1] -> at
    }
    for (int v : Neighbors(after)) {  // new arc seq[i] -> after, j = q
      const int i = r.pos[static_cast<std::size_t>(v)];
      if (i >= first && i < q && TryReverse(r, i, q)) return true;
    }
    return false;
  }

  // Or-opt moves of the 1..3-visit segments that start or end at position q.
  bool OrOptAt(Route& r, int q) {
    const int first = prefix_len_ + 1;
    const int last = r.size() - 2;
    for (int seg = 1; seg <= 3; ++seg) {
      if (q + seg - 1 <= last && TryMoveSegment(r, q, seg)) return true;
      if (seg > 1 && q - seg + 1 >= first && TryMoveSegment(r, q - seg + 1, seg)) return true;
    }
    return false;
  }

  // Swaps of the visit at q with a visit that is a neighbour of q's predecessor or successor.
  bool SwapAt(Route& r, int q) {
    const int first = prefix_len_ + 1;
    const int last = r.size() - 2;
    for (int side = -1; side <= 1; side += 2) {
      for (int y : Neighbors(r.seq[static_cast<std::size_t>(q + side)])) {
        const int j = r.pos[static_cast<std::size_t>(y)];
        if (j < first || j > last || std::abs(j - q) < 2) continue;
        if (TrySwap(r, std::min(q, j), std::max(q, j))) return true;
      }
    }
    return false;
  }

  bool TryReverse(Route& r, int i, int j) {
    const bool has_e = m_.has_energy();
    const auto ui = static_cast<std::size_t>(i);
    const auto uj = static_cast<std::size_t>(j);
    const int a = r.seq[ui - 1];
    const int si = r.seq[ui];
    const int sj = r.seq[uj];
    const int b = r.seq[uj + 1];
    const double dt = m_.T(a, sj) + (r.rcum_t[uj] - r.rcum_t[ui]) + m_.T(si, b) - m_.T(a, si) -
                      (r.cum_t[uj] - r.cum_t[ui]) - m_.T(sj, b);
    double de = 0;
    if (has_e) {
      de = m_.E(a, sj) + (r.rcum_e[uj] - r.rcum_e[ui]) + m_.E(si, b) - m_.E(a, si) -
           (r.cum_e[uj] - r.cum_e[ui]) - m_.E(sj, b);
    }
    if (m_.Cost(dt, de, 0) >= -1e-10) return false;
    if (has_e && r.energy + de > m_.energy_budget + kTol) return false;
    scratch_.assign(r.seq.begin() + i, r.seq.begin() + j + 1);
    std::reverse(scratch_.begin(), scratch_.end());
    if (!SpanFeasible(m_, r, i - 1, scratch_.data(), static_cast<int>(scratch_.size()), j + 1)) {
      return false;
    }
    std::reverse(r.seq.begin() + i, r.seq.begin() + j + 1);
    Recompute(m_, r);
    touched_.push_back(i);
    touched_.push_back(j);
    return true;
  }

  // The parts of an or-opt move's cost that do not depend on where the segment goes.
  struct SegmentMove {
    int i = 0;
    int seg = 0;
    int last_pos = 0;
    int s0 = 0;
    int s1 = 0;
    double removal_t = 0;  // T(a, b) - T(a, s0) - T(s1, b): taking the segment out
    double removal_e = 0;
    double reverse_t = 0;  // reversed inner travel minus forward inner travel
    double reverse_e = 0;
  };

  bool TryMoveSegment(Route& r, int i, int seg) {
    SegmentMove mv;
    mv.i = i;
    mv.seg = seg;
    mv.last_pos = i + seg - 1;
    const auto ui = static_cast<std::size_t>(i);
    const auto ul = static_cast<std::size_t>(mv.last_pos);
    const int a = r.seq[ui - 1];
    const int b = r.seq[ul + 1];
    mv.s0 = r.seq[ui];
    mv.s1 = r.seq[ul];
    mv.removal_t = m_.T(a, b) - m_.T(a, mv.s0) - m_.T(mv.s1, b);
    mv.reverse_t = (r.rcum_t[ul] - r.rcum_t[ui]) - (r.cum_t[ul] - r.cum_t[ui]);
    if (m_.has_energy()) {
      mv.removal_e = m_.E(a, b) - m_.E(a, mv.s0) - m_.E(mv.s1, b);
      mv.reverse_e = (r.rcum_e[ul] - r.rcum_e[ui]) - (r.cum_e[ul] - r.cum_e[ui]);
    }
    const int len = r.size();
    const bool has_e = m_.has_energy();
    for (int rev = 0; rev < (seg > 1 ? 2 : 1); ++rev) {
      const int head = rev ? mv.s1 : mv.s0;
      const int tail = rev ? mv.s0 : mv.s1;
      const double inner_t = mv.removal_t + (rev ? mv.reverse_t : 0.0);
      const double inner_e = mv.removal_e + (rev ? mv.reverse_e : 0.0);
      // The cheap part of the test stays in this loop (most gaps fail it); only improving gaps
      // go on to the feasibility pass.
      const auto try_gap = [&](int k) {
        if (k < prefix_len_ || k >= len - 1 || (k >= i - 1 && k <= mv.last_pos)) return false;
        const int c = r.seq[static_cast<std::size_t>(k)];
        const int d = r.seq[static_cast<std::size_t>(k) + 1];
        const double dt = m_.T(c, head) + m_.T(tail, d) - m_.T(c, d) + inner_t;
        double de = 0;
        if (has_e) de = m_.E(c, head) + m_.E(tail, d) - m_.E(c, d) + inner_e;
        if (m_.Cost(dt, de, 0) >= -1e-10) return false;
        if (has_e && r.energy + de > m_.energy_budget + kTol) return false;
        return ApplyIfFeasible(r, mv, k, rev != 0);
      };
      for (int c : Neighbors(head)) {  // c -> head: insert after c
        if (try_gap(r.pos[static_cast<std::size_t>(c)])) return true;
      }
      for (int d : Neighbors(tail)) {  // tail -> d: insert before d
        const int pd = r.pos[static_cast<std::size_t>(d)];
        if (pd >= 1 && try_gap(pd - 1)) return true;
      }
    }
    return false;
  }

  // Moves the segment (reversed if asked) into the gap after position k when that keeps the route
  // feasible; the caller has checked that it cuts the cost.
  bool ApplyIfFeasible(Route& r, const SegmentMove& mv, int k, bool rev) {
    const int i = mv.i;
    const int seg = mv.seg;
    const int last_pos = mv.last_pos;
    if (!SegmentMoveFeasible(r, mv, k, rev)) return false;
    // The changed stretch, in its new order, between two unchanged positions.
    scratch_.clear();
    int before;
    int after;
    if (k < i) {
      before = k;
      after = last_pos + 1;
      AppendSegment(r, i, seg, rev);
      scratch_.insert(scratch_.end(), r.seq.begin() + k + 1, r.seq.begin() + i);
    } else {
      before = i - 1;
      after = k + 1;
      scratch_.insert(scratch_.end(), r.seq.begin() + last_pos + 1, r.seq.begin() + k + 1);
      AppendSegment(r, i, seg, rev);
    }
    std::copy(scratch_.begin(), scratch_.end(), r.seq.begin() + before + 1);
    Recompute(m_, r);
    touched_.push_back(before + 1);
    touched_.push_back(after - 1);
    // The segment's new ends, and where it was cut out.
    const int moved_first = k < i ? k + 1 : k - seg + 1;
    touched_.push_back(moved_first);
    touched_.push_back(moved_first + seg - 1);
    touched_.push_back(k < i ? last_pos : i - 1);
    return true;
  }

  // Feasibility of moving the segment into the gap after k, by a forward pass over the changed
  // stretch that copies nothing and skips ahead where it can: once a shifted visit starts at
  // exactly its old time (the change was absorbed by waiting), everything up to the next changed
  // arc is as before.
  bool SegmentMoveFeasible(const Route& r, const SegmentMove& mv, int k, bool rev) const {
    int prev;
    double t;  // departure from prev
    const auto serve = [&](int v) {
      const auto uv = static_cast<std::size_t>(v);
      const double s = std::max(t + m_.T(prev, v), m_.open[uv]);
      if (s > m_.close[uv] + kTol) return false;
      t = s + m_.svc[uv];
      prev = v;
      return true;
    };
    const auto serve_segment = [&]() {
      if (rev) {
        for (int q = mv.last_pos; q >= mv.i; --q) {
          if (!serve(r.seq[static_cast<std::size_t>(q)])) return false;
        }
      } else {
        for (int q = mv.i; q <= mv.last_pos; ++q) {
          if (!serve(r.seq[static_cast<std::size_t>(q)])) return false;
        }
      }
      return true;
    };
    // Serves old positions [from, to] in order; false on a violation. Once a visit starts at its
    // old time, the rest of the stretch is unchanged: jump to the old departure from `to`.
    const auto serve_shifted = [&](int from, int to) {
      for (int q = from; q <= to; ++q) {
        const auto uq = static_cast<std::size_t>(q);
        const int v = r.seq[uq];
        if (!serve(v)) return false;
        if (t - m_.svc[static_cast<std::size_t>(v)] == r.st[uq]) {
          const int last = r.seq[static_cast<std::size_t>(to)];
          t = r.st[static_cast<std::size_t>(to)] + m_.svc[static_cast<std::size_t>(last)];
          prev = last;
          return true;
        }
      }
      return true;
    };
    if (k < mv.i) {  // [.. c] segment [d .. a] [b ..]
      prev = r.seq[static_cast<std::size_t>(k)];
      t = r.st[static_cast<std::size_t>(k)] + m_.svc[static_cast<std::size_t>(prev)];
      if (!serve_segment() || !serve_shifted(k + 1, mv.i - 1)) return false;
      const int after = mv.last_pos + 1;
      return t + m_.T(prev, r.seq[static_cast<std::size_t>(after)]) <=
             r.lat[static_cast<std::size_t>(after)] + kTol;
    }
    // [.. a] [b .. c] segment [d ..]
    prev = r.seq[static_cast<std::size_t>(mv.i - 1)];
    t = r.st[static_cast<std::size_t>(mv.i - 1)] + m_.svc[static_cast<std::size_t>(prev)];
    if (!serve_shifted(mv.last_pos + 1, k) || !serve_segment()) return false;
    return t + m_.T(prev, r.seq[static_cast<std::size_t>(k + 1)]) <=
           r.lat[static_cast<std::size_t>(k + 1)] + kTol;
  }

  void AppendSegment(const Route& r, int i, int seg, bool reversed) {
    if (reversed) {
      for (int q = i + seg - 1; q >= i; --q) scratch_.push_back(r.seq[static_cast<std::size_t>(q)]);
    } else {
      scratch_.insert(scratch_.end(), r.seq.begin() + i, r.seq.begin() + i + seg);
    }
  }

  // Exchange two visits at least two apart (adjacent ones are or-opt moves).
  bool TrySwap(Route& r, int i, int j) {
    const bool has_e = m_.has_energy();
    const auto ui = static_cast<std::size_t>(i);
    const auto uj = static_cast<std::size_t>(j);
    const int a = r.seq[ui - 1];
    const int x = r.seq[ui];
    const int b = r.seq[ui + 1];
    const int c = r.seq[uj - 1];
    const int y = r.seq[uj];
    const int d = r.seq[uj + 1];
    const double dt = m_.T(a, y) + m_.T(y, b) + m_.T(c, x) + m_.T(x, d) - m_.T(a, x) - m_.T(x, b) -
                      m_.T(c, y) - m_.T(y, d);
    const double de = has_e ? m_.E(a, y) + m_.E(y, b) + m_.E(c, x) + m_.E(x, d) - m_.E(a, x) -
                                  m_.E(x, b) - m_.E(c, y) - m_.E(y, d)
                            : 0.0;
    if (m_.Cost(dt, de, 0) >= -1e-10) return false;
    if (has_e && r.energy + de > m_.energy_budget + kTol) return false;
    scratch_.assign(r.seq.begin() + i, r.seq.begin() + j + 1);
    std::swap(scratch_.front(), scratch_.back());
    if (!SpanFeasible(m_, r, i - 1, scratch_.data(), static_cast<int>(scratch_.size()), j + 1)) {
      return false;
    }
    std::swap(r.seq[ui], r.seq[uj]);
    Recompute(m_, r);
    touched_.push_back(i);
    touched_.push_back(j);
    return true;
  }

  struct NeighborRange {
    const int* first;
    const int* last;
    const int* begin() const { return first; }
    const int* end() const { return last; }
  };
  NeighborRange Neighbors(int v) const {
    const int* base = neighbors_.data() + static_cast<std::size_t>(v) * neighbor_k_;
    return {base, base + neighbor_k_};
  }

  // Each node's nearest other nodes by round-trip travel (depots included), the candidate new
  // neighbours of the local search: granular neighbourhoods keep a pass near-linear in the route
  // length, which matters for 1000 goals, and lose little because good routes rarely join goals
  // far apart.
  void BuildNeighbors(int count) {
    const int n = m_.n;
    neighbor_k_ = static_cast<std::size_t>(std::max(0, std::min(count, n - 1)));
    neighbors_.assign(static_cast<std::size_t>(n) * neighbor_k_, 0);
    std::vector<std::pair<double, int>> all;
    all.reserve(static_cast<std::size_t>(n));
    for (int v = 0; v < n; ++v) {
      all.clear();
      for (int u = 0; u < n; ++u) {
        if (u != v) all.push_back({m_.T(v, u) + m_.T(u, v), u});
      }
      const auto k = static_cast<std::ptrdiff_t>(neighbor_k_);
      std::partial_sort(all.begin(), all.begin() + k, all.end());
      for (std::size_t q = 0; q < neighbor_k_; ++q) {
        neighbors_[static_cast<std::size_t>(v) * neighbor_k_ + q] = all[q].second;
      }
    }
  }

  const Model& m_;
  FastRng rng_;
  int prefix_len_ = 0;
  std::vector<int> cand_;
  std::vector<Insertion> cache_;
  std::vector<double> pow_value_;
  std::vector<int> scratch_;
  std::vector<int> removal_;
  std::vector<std::pair<double, int>> ranked_;
  std::vector<char> dirty_;     // per node: in queue_
  std::vector<int> queue_;      // dirty goals still to examine
  std::vector<int> touched_;    // route positions whose arcs the last move changed
  std::vector<int> neighbors_;  // neighbor_k_ per node, nearest first
  std::size_t neighbor_k_ = 0;
  Clock::time_point deadline_;
};

RouteSolution ToSolution(const Route& r) {
  RouteSolution s;
  const int len = r.size();
  s.visits.assign(r.seq.begin() + 1, r.seq.end() - 1);
  s.service_start_s.assign(r.st.begin() + 1, r.st.begin() + (len - 1));
  s.end_time_s = r.arr[static_cast<std::size_t>(len - 1)];
  s.value = r.value;
  s.energy_wh = r.energy;
  s.storage_bytes = r.storage;
  return s;
}

// Sum of the values of the goals that fit into the committed route on their own: no plan can
// collect more (when travel obeys the triangle inequality), so reaching it ends the search.
double ValueUpperBound(const Model& m, const Route& prefix_route) {
  double total = prefix_route.value;
  for (int v : m.free_goals) {
    if (BestInsertion(m, prefix_route, v, static_cast<int>(m.prefix.size())).gap >= 0) {
      total += m.value[static_cast<std::size_t>(v)];
    }
  }
  return total;
}

}  // namespace

const ParameterTable<RouteOptimizerOptions>& RouteOptimizerOptions::Parameters() {
  static const ParameterTable<RouteOptimizerOptions> table({
      {"max_iterations", &RouteOptimizerOptions::max_iterations, ParameterRange::AtLeast(0), "",
       "destroy-and-repair iterations after the initial solution (what makes a run reproducible)"},
      {"time_limit_s", &RouteOptimizerOptions::time_limit_s, ParameterRange::Above(0), "s",
       "wall-clock budget for the whole call, initial solution included"},
      {"max_stagnant_iterations", &RouteOptimizerOptions::max_stagnant_iterations,
       ParameterRange::AtLeast(0), "", "stop after this many without a better plan; 0: never"},
      {"seed", &RouteOptimizerOptions::seed, ParameterRange::AtLeast(0), "",
       "of the search's random choices"},
      {"max_removal_fraction", &RouteOptimizerOptions::max_removal_fraction,
       ParameterRange::OpenClosed(0, 1), "",
       "largest share of the free visits one destroy removes"},
      {"max_removed_visits", &RouteOptimizerOptions::max_removed_visits, ParameterRange::AtLeast(1),
       "", "hard cap on the visits one destroy removes"},
      {"temperature_fraction", &RouteOptimizerOptions::temperature_fraction,
       ParameterRange::AtLeast(0), "",
       "annealing temperature, of the best plan's value; 0: accept only as-good plans"},
      {"local_search_value_fraction", &RouteOptimizerOptions::local_search_value_fraction,
       ParameterRange::Closed(0, 1), "",
       "a candidate this close to the current plan's value gets the local search"},
      {"neighbor_count", &RouteOptimizerOptions::neighbor_count, ParameterRange::AtLeast(1), "",
       "goals the local search tries to join each goal to (granular neighbourhoods)"},
      {"restart_stagnant_iterations", &RouteOptimizerOptions::restart_stagnant_iterations,
       ParameterRange::AtLeast(1), "",
       "go back to the best plan after this many without improving"},
  });
  return table;
}

Status RouteOptimizerOptions::Validate(std::string_view source) const {
  return Parameters().Validate(*this, source);
}

const char* RouteTerminationName(RouteTermination termination) {
  switch (termination) {
    case RouteTermination::kIterationLimit:
      return "iteration_limit";
    case RouteTermination::kTimeLimit:
      return "time_limit";
    case RouteTermination::kStagnation:
      return "stagnation";
    case RouteTermination::kUpperBoundReached:
      return "upper_bound_reached";
    case RouteTermination::kInfeasiblePrefix:
      return "infeasible_prefix";
    case RouteTermination::kInvalidInput:
      return "invalid_input";
  }
  return "unknown";
}

RouteOptimizerSummary OptimizeRoute(const RouteProblem& problem,
                                    const RouteOptimizerOptions& options,
                                    const RouteSolution* warm_start) {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point t0 = Clock::now();
  const auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  RouteOptimizerSummary summary;
  const auto finish = [&](RouteTermination type, std::string detail) {
    summary.termination_type = type;
    summary.termination = detail.empty()
                              ? std::string(RouteTerminationName(type))
                              : fmt::format("{}: {}", RouteTerminationName(type), detail);
    summary.elapsed_s = elapsed();
    return summary;
  };
  if (auto s = options.Validate(); !s)
    return finish(RouteTermination::kInvalidInput, s.error().message);
  if (auto s = problem.Validate(); !s)
    return finish(RouteTermination::kInvalidInput, s.error().message);

  const Model m = BuildModel(problem);
  // The time limit covers the whole call: the initial plan's construction stops at it too (a
  // 5,000-goal instance takes far longer to fill greedily than a typical limit).
  const auto deadline =
      t0 + std::chrono::duration_cast<Clock::duration>(
               std::chrono::duration<double>(std::min(options.time_limit_s, 1e9)));
  Search search(m, options, deadline);
  const int prefix_len = search.prefix_len();

  Route prefix_route = MakeRoute(m, m.prefix);
  if (!prefix_route.feasible) {
    summary.best = ToSolution(prefix_route);
    return finish(RouteTermination::kInfeasiblePrefix,
                  fmt::format("the committed prefix breaks a constraint at route position {}",
                              prefix_route.violation));
  }
  const double upper_bound = ValueUpperBound(m, prefix_route);

  // Initial plan: the warm start repaired, or the committed prefix; then greedy fill and polish.
  Route current = prefix_route;
  if (warm_start != nullptr) {
    std::vector<int> goals = m.prefix;
    std::vector<bool> used(static_cast<std::size_t>(m.n), false);
    for (int v : m.prefix) used[static_cast<std::size_t>(v)] = true;
    for (int v : warm_start->visits) {
      if (v < kRouteFirstGoalNode || v >= m.n || used[static_cast<std::size_t>(v)]) continue;
      used[static_cast<std::size_t>(v)] = true;
      goals.push_back(v);
    }
    current = MakeRoute(m, goals);
    const bool ok = MakeFeasible(m, current, prefix_len, &summary.shed_by_repair);
    assert(ok);  // the prefix alone is feasible, so shedding free goals always ends feasible
    (void)ok;
  }
  search.Repair(current, 2.0, 0.0);
  search.ImproveTravel(current, true);
  search.Replace(current);
  search.Repair(current, 2.0, 0.0);
  Route best = current;
  summary.best_elapsed_s = elapsed();
  const bool construction_cut = search.Expired();

  const double time_limit_s = options.time_limit_s;
  RouteTermination termination = RouteTermination::kIterationLimit;
  int iter = 0;
  int stagnant = 0;
  int since_restart = 0;
  Route candidate;
  for (; iter < options.max_iterations; ++iter) {
    if (best.value >= upper_bound - kValueEps) {
      termination = RouteTermination::kUpperBoundReached;
      break;
    }
    const double t_s = elapsed();
    if (t_s >= time_limit_s) {
      termination = RouteTermination::kTimeLimit;
      break;
    }
    if (options.max_stagnant_iterations > 0 && stagnant >= options.max_stagnant_iterations) {
      termination = RouteTermination::kStagnation;
      break;
    }
    candidate = current;
    const int free_count = candidate.size() - 2 - prefix_len;
    // Short plans may be torn down whole (a fraction of three visits is one or two, too little
    // to leave a basin); long ones lose at most the configured share.
    const int k_max =
        std::max(std::min(free_count, 4),
                 std::min(options.max_removed_visits,
                          static_cast<int>(std::ceil(options.max_removal_fraction * free_count))));
    if (k_max > 0) search.Destroy(candidate, 1 + search.Below(k_max));
    if (!candidate.feasible) MakeFeasible(m, candidate, prefix_len, nullptr);
    // Half the repairs are greedy, half shake the ranking by up to +-100 %: without that, a
    // repair keeps re-inserting the goals it just removed.
    const double alpha = 1.0 + 2.0 * search.Uniform();
    const double noise = search.Uniform() < 0.5 ? 0.0 : search.Uniform();
    search.Repair(candidate, alpha, noise);
    // Polishing a candidate far below the current plan is mostly wasted: it is rejected anyway.
    if (candidate.value >=
        current.value * (1.0 - options.local_search_value_fraction) - kValueEps) {
      search.ImproveTravel(candidate, false);
      search.Replace(candidate);
      search.Repair(candidate, alpha, noise);
    }

    bool accept = false;
    if (Better(m, candidate, current)) {
      accept = true;
    } else if (candidate.value >= current.value - kValueEps) {
      accept = true;  // equal value, longer route: a sideways step across the plateau
    } else {
      // A constant temperature, scaled to the plan's value: a schedule that cools with the
      // elapsed time would make the search depend on the clock, and one that cools with the
      // iteration budget would make a long budget search hotter at the same point. Returning to
      // the best plan on stagnation does the intensification instead.
      const double temperature = options.temperature_fraction * best.value;
      if (temperature > 0) {
        accept = search.Uniform() < std::exp((candidate.value - current.value) / temperature);
      }
    }
    if (accept) std::swap(current, candidate);
    if (Better(m, current, best)) {
      best = current;
      stagnant = 0;
      since_restart = 0;
      summary.best_iteration = iter + 1;
      summary.best_elapsed_s = elapsed();
    } else {
      ++stagnant;
      if (++since_restart >= options.restart_stagnant_iterations) {
        current = best;
        since_restart = 0;
      }
    }
  }
  summary.iterations = iter;
  summary.best = ToSolution(best);
  // The independent evaluator has the last word on every plan that leaves the optimizer.
  auto checked = EvaluateRoute(problem, summary.best.visits);
  assert(checked);
  if (checked) summary.best = std::move(*checked);
  return finish(termination,
                fmt::format("{} iterations, best value {}{}", iter, summary.best.value,
                            construction_cut ? " (the time limit ran out while the initial plan "
                                               "was being built)"
                                             : ""));
}

}  // namespace aeroasis
