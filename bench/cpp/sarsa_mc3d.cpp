// A C++ stand-in for the authors' learner, for a side-by-side speed measurement (bench/bench.py).
//
// The same algorithm as l3_agent.core.td with the Table-2 settings: 3D mountain car (paper
// Eq. 9, no wall stops, 5000-step cap, fixed start), CMAC tile coding with 16 tilings hashed
// into 102400 weights (Sutton's tiles.C scheme, one tile set per action), SARSA(lambda) with
// replacing traces, other actions' traces cleared, at most 1000 traces, floor 0.01,
// alpha = 0.2 / 16, lambda = 0.95, gamma = 1, greedy choice with random tie-breaking.
// Written for this project (not the authors' code, which is not available here); the hash
// table comes from a xorshift generator, so its episodes are not ours, only its work per step.
//
//   g++ -O2 -o sarsa_mc3d sarsa_mc3d.cpp && ./sarsa_mc3d EPISODES
// prints: steps seconds

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <vector>

namespace {

constexpr int kTilings = 16, kMemory = 102400, kActions = 5, kDims = 4, kMaxTraces = 1000;
constexpr int kMaxSteps = 5000, kTable = 2048, kStride = 449;
constexpr double kAlpha = 0.2 / kTilings, kLambda = 0.95, kFloor = 0.01;

uint64_t rng_state = 0x9E3779B97F4A7C15ull;
double uniform() {
  rng_state ^= rng_state >> 12;
  rng_state ^= rng_state << 25;
  rng_state ^= rng_state >> 27;
  return static_cast<double>((rng_state * 2685821657736338717ull) >> 11) * (1.0 / 9007199254740992.0);
}

int64_t table[kTable];
std::vector<double> theta(kMemory, 0.0);
std::vector<int> where(kMemory, -1);
int trace_tile[kMaxTraces];
double trace_value[kMaxTraces];
int traces = 0;
double trace_floor = kFloor;

int64_t floor_mod(int64_t x, int64_t m) { int64_t r = x % m; return r < 0 ? r + m : r; }

// state order (x, x_dot, y, y_dot); tiled as (x, y, x_dot, y_dot) like the authors' code
void active_tiles(const double* s, int out[kActions][kTilings]) {
  static const int order[kDims] = {0, 2, 1, 3};
  static const double width[kDims] = {0.2125, 0.0175, 0.2125, 0.0175};
  int64_t q[kDims];
  for (int i = 0; i < kDims; ++i) q[i] = static_cast<int64_t>(std::floor(s[order[i]] / width[order[i]] * kTilings));
  for (int j = 0; j < kTilings; ++j) {
    int64_t partial = 0;
    for (int i = 0; i < kDims; ++i) {
      int64_t coord = q[i] - floor_mod(q[i] - j * (1 + 2 * i), kTilings);
      partial += table[floor_mod(coord + kStride * i, kTable)];
    }
    partial += table[(j + kStride * kDims) % kTable];
    for (int a = 0; a < kActions; ++a) out[a][j] = static_cast<int>((partial + table[(a + kStride * (kDims + 1)) % kTable]) % kMemory);
  }
}

void remove_trace(int loc) {
  where[trace_tile[loc]] = -1;
  --traces;
  if (loc != traces) {
    trace_tile[loc] = trace_tile[traces];
    trace_value[loc] = trace_value[traces];
    where[trace_tile[loc]] = loc;
  }
}

void set_trace(int f) {
  if (where[f] >= 0) { trace_value[where[f]] = 1.0; return; }
  while (traces >= kMaxTraces) {
    trace_floor *= 1.1;
    for (int k = traces - 1; k >= 0; --k) if (trace_value[k] < trace_floor) remove_trace(k);
  }
  trace_tile[traces] = f; trace_value[traces] = 1.0; where[f] = traces; ++traces;
}

void q_row(int f[kActions][kTilings], double* q) {
  for (int a = 0; a < kActions; ++a) { double t = 0; for (int j = 0; j < kTilings; ++j) t += theta[f[a][j]]; q[a] = t; }
}

int choose(const double* q) {
  int best = 0, ties = 1;
  for (int a = 1; a < kActions; ++a) {
    if (q[a] > q[best]) { best = a; ties = 1; }
    else if (q[a] == q[best] && uniform() * ++ties < 1.0) best = a;
  }
  return best;
}

bool step(double* s, int action) {
  static const double push[kActions][2] = {{0, 0}, {-1, 0}, {1, 0}, {0, -1}, {0, 1}};
  bool goal = true;
  for (int k = 0; k < 2; ++k) {
    double v = s[2 * k + 1] + 0.001 * push[action][k] - 0.0025 * std::cos(3.0 * s[2 * k]);
    v = std::fmin(std::fmax(v, -0.07), 0.07);
    double x = std::fmin(std::fmax(s[2 * k] + v, -1.2), 0.6);
    s[2 * k] = x; s[2 * k + 1] = v;
    if (x < 0.5) goal = false;
  }
  return goal;
}

}  // namespace

int main(int argc, char** argv) {
  int episodes = argc > 1 ? std::atoi(argv[1]) : 100;
  for (int k = 0; k < kTable; ++k) table[k] = static_cast<int64_t>(uniform() * 4294967296.0);
  long long total_steps = 0;
  auto t0 = std::chrono::steady_clock::now();
  int feats[kActions][kTilings];
  double q[kActions];
  for (int e = 0; e < episodes; ++e) {
    double s[kDims] = {-0.5, 0.0, -0.5, 0.0};
    for (int k = 0; k < traces; ++k) where[trace_tile[k]] = -1;
    traces = 0;
    active_tiles(s, feats);
    q_row(feats, q);
    int a = choose(q);
    for (int t = 1; t <= kMaxSteps; ++t) {
      for (int b = 0; b < kActions; ++b)
        if (b != a) for (int j = 0; j < kTilings; ++j) if (where[feats[b][j]] >= 0) remove_trace(where[feats[b][j]]);
      for (int j = 0; j < kTilings; ++j) set_trace(feats[a][j]);
      bool done = step(s, a);
      double delta = -1.0 - q[a];
      active_tiles(s, feats);
      q_row(feats, q);
      int next = a;
      if (!done) { next = choose(q); delta += q[next]; }
      for (int k = traces - 1; k >= 0; --k) {
        theta[trace_tile[k]] += kAlpha * delta * trace_value[k];
        trace_value[k] *= kLambda;
        if (trace_value[k] < trace_floor) remove_trace(k);
      }
      q_row(feats, q);
      a = next;
      ++total_steps;
      if (done) break;
    }
  }
  double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("%lld %.6f\n", total_steps, seconds);
  return 0;
}
