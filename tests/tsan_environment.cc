// Under ThreadSanitizer, TBB runs every parallel loop on the calling thread: its scheduler is
// not instrumented, so TSan cannot see the synchronization between its workers and would
// report races that are not there. The races left to find are those between our threads.
#if defined(__SANITIZE_THREAD__)
#include <tbb/global_control.h>

namespace {
const tbb::global_control kOneThread(tbb::global_control::max_allowed_parallelism, 1);
}  // namespace
#endif
