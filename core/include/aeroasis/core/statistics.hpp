#pragma once
// Order statistics and process CPU time, one definition for every module, tool and benchmark.
#include <span>
#include <vector>

namespace aeroasis {

// The median: the middle value, or the mean of the two middle values of an even count. Reorders
// `values`. Not a number for none (a figure that cannot exist shows as nan, never as 0).
double MedianInPlace(std::span<double> values);
inline double Median(std::vector<double> values) { return MedianInPlace(values); }

// The q-quantile (q in [0, 1]) with linear interpolation between order statistics (Hyndman and
// Fan type 7, numpy's default). Not a number for none.
double Quantile(std::vector<double> values, double q);

// The CPU seconds this process has used, user and system, all threads (getrusage): a steadier
// figure than the wall clock on a shared machine.
double ProcessCpuSeconds();

// The CPU milliseconds the calling thread has used (CLOCK_THREAD_CPUTIME_ID): the cost of a
// stage itself, unaffected by other processes competing for the cores.
double ThreadCpuMs();

}  // namespace aeroasis
