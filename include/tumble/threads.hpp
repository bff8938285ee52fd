// Threads for the parallel parts of a step: collision queries per candidate pair, each term's
// derivatives and each energy value (OpenMP). Results are bitwise independent of the count:
// every parallel loop writes one result per item, and results are combined in item order
// (concatenated, added to the system, summed), never in the order threads finish.
#pragma once

namespace tumble {

// The number of threads parallel loops use from now on (>= 1; larger than the machine's cores
// is allowed). The default is OpenMP's (omp_get_max_threads: OMP_NUM_THREADS if set, else every
// core), as MuJoCo's thread pool and Drake's parallelism default to the hardware concurrency.
void set_thread_count(int threads);
int thread_count();

}  // namespace tumble
