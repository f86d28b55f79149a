#include "schedule.hpp"

#include <map>
#include <stdexcept>

namespace metacell::query {

std::vector<Job> make_jobs(const std::vector<std::vector<std::int64_t>>& active_per_iso) {
  std::map<std::int64_t, std::vector<std::uint32_t>> by_metacell;
  for (std::size_t iso = 0; iso < active_per_iso.size(); ++iso)
    for (std::int64_t id : active_per_iso[iso]) {
      auto& isos = by_metacell[id];
      if (isos.empty() || isos.back() != iso) isos.push_back(static_cast<std::uint32_t>(iso));
    }
  std::vector<Job> jobs;
  jobs.reserve(by_metacell.size());
  for (auto& [id, isos] : by_metacell) jobs.push_back({id, std::move(isos)});
  return jobs;
}

std::pair<std::size_t, std::size_t> static_share(std::size_t jobs, std::size_t worker, std::size_t workers) {
  if (workers == 0 || worker >= workers) throw std::invalid_argument("static_share: no such worker");
  return {jobs * worker / workers, jobs * (worker + 1) / workers};
}

std::vector<std::int64_t> encode_job(const Job& job) {
  std::vector<std::int64_t> m{job.metacell, static_cast<std::int64_t>(job.isos.size())};
  m.insert(m.end(), job.isos.begin(), job.isos.end());
  return m;
}

namespace {
Job decode_at(const std::vector<std::int64_t>& m, std::size_t& at) {
  if (at + 2 > m.size()) throw std::runtime_error("job message truncated");
  Job job{m[at], {}};
  const std::int64_t count = m[at + 1];
  at += 2;
  if (count < 0 || static_cast<std::size_t>(count) > m.size() - at) throw std::runtime_error("job message truncated");
  for (std::int64_t i = 0; i < count; ++i) job.isos.push_back(static_cast<std::uint32_t>(m[at++]));
  return job;
}
}  // namespace

Job decode_job(const std::vector<std::int64_t>& message) {
  if (message.size() == 1 && message[0] == -1) return {};
  std::size_t at = 0;
  return decode_at(message, at);
}

std::vector<std::int64_t> encode_jobs(const std::vector<Job>& jobs) {
  std::vector<std::int64_t> m;
  for (const Job& j : jobs) {
    const auto one = encode_job(j);
    m.insert(m.end(), one.begin(), one.end());
  }
  return m;
}

std::vector<Job> decode_jobs(const std::vector<std::int64_t>& message) {
  std::vector<Job> jobs;
  for (std::size_t at = 0; at < message.size();) jobs.push_back(decode_at(message, at));
  return jobs;
}

}  // namespace metacell::query
