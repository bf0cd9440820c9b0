#include "sweep_mpi.h"

#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "base/error.h"
#include "cli/exit_codes.h"

#ifdef VOLSHADOW_MPI
#include <mpi.h>
#endif

namespace vs::sweep {

bool launchedByMpi() {
  // One rank (srun of a single task, mpirun -np 1) runs the sweep in-process as it is.
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"})
    if (const char* size = std::getenv(v)) return std::atoi(size) > 1;
  return false;
}

#ifdef VOLSHADOW_MPI
namespace {

struct MpiSession {
  MpiSession() { MPI_Init(nullptr, nullptr); }
  ~MpiSession() { MPI_Finalize(); }
};

// Runs `body`, turning an exception into this rank's exit code and one line on stderr.
int guarded(int rank, const std::function<void()>& body) {
  try {
    body();
    return exit_code::kOk;
  } catch (const InputError& e) {
    std::fprintf(stderr, "volshadow: error: rank %d: %s\n", rank, e.what());
    return exit_code::kBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "volshadow: internal error: rank %d: %s\n", rank, e.what());
    return exit_code::kInternal;
  }
}

int worst(int code) {
  int all = code;
  MPI_Allreduce(&code, &all, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  return all;
}

}  // namespace

int runMpi(const Plan& plan, const std::function<void(size_t)>& job,
           const std::function<void()>& merge) {
  MpiSession session;
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const size_t refs = plan.references.size(), all = plan.jobCount();
  auto phase = [&](size_t begin, size_t end) {
    return worst(guarded(rank, [&] {
      for (size_t j = begin; j < end; ++j)
        if (int((j - begin) % size_t(size)) == rank) job(j);
    }));
  };
  if (int code = phase(0, refs); code != exit_code::kOk) return code;
  if (int code = phase(refs, all); code != exit_code::kOk) return code;
  int code = rank == 0 ? guarded(rank, merge) : exit_code::kOk;
  return worst(code);
}
#else
int runMpi(const Plan&, const std::function<void(size_t)>&, const std::function<void()>&) {
  throw InputError("<command line>", "mpirun",
                   "this volshadow was built without MPI (VOLSHADOW_MPI=OFF): run the jobs with "
                   "--job N and then --merge");
}
#endif

}  // namespace vs::sweep
