// Jobs for the workers: one active meta-cell each, with the isovalues whose stab list holds it.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

namespace metacell::query {

struct Job {
  std::int64_t metacell = -1;
  std::vector<std::uint32_t> isos;  // indices into the --iso list, ascending
};

// Merges the per-isovalue stab lists (each ascending) into jobs ordered by meta-cell id, so a
// meta-cell active for several isovalues is read once.
std::vector<Job> make_jobs(const std::vector<std::vector<std::int64_t>>& active_per_iso);

// The contiguous share [first, last) of `jobs` jobs for worker `worker` of `workers`.
std::pair<std::size_t, std::size_t> static_share(std::size_t jobs, std::size_t worker, std::size_t workers);

// Flat int64 form for MPI messages: metacell, count, isos... per job; {-1} means "no more work".
std::vector<std::int64_t> encode_job(const Job& job);
Job decode_job(const std::vector<std::int64_t>& message);
std::vector<std::int64_t> encode_jobs(const std::vector<Job>& jobs);
std::vector<Job> decode_jobs(const std::vector<std::int64_t>& message);

}  // namespace metacell::query
