// cluster.cpp: the ranks' protocol (cluster.h).
//
// Every collective is part of a step, and every rank makes the same steps:
//   1. MPI_Allreduce (max) of the control word {stop, busy, error}: stop when
//      a rank was interrupted (Ctrl-C, SIGTERM from mpirun) or used up the
//      time limit; busy while a rank still renders; error = size - rank of
//      the lowest failing rank (0: none).
//   2. error: the failing rank broadcasts its message; every rank ends with
//      "rank R: message" (rank 0 prints it) and a non-zero exit.
//   3. else, with an error log: rank 0 reduces the weighted images and logs.
// A rank steps from its monitoring loop while it renders (poll) and, done,
// steps on until no rank is busy (finish), then the final merge. A rank that
// fails outside a render (fail) makes its steps with the error set, so the
// others are never left waiting in a collective; a rank that dies outright is
// ended by the MPI launcher, which ends the job.
#include "cluster.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>

#ifdef MLT_HAVE_MPI
#include <mpi.h>
#endif

#include <thread>

#include "error.h"
#include "error_log.h"
#include "settings.h"

namespace mlt {

#ifdef MLT_HAVE_MPI
// Waits for a non-blocking collective by testing and sleeping: a blocking
// one spins a core while the ranks' steps are out of phase, and that core
// belongs to this rank's devices.
static void wait_for(MPI_Request& r) {
    int done = 0;
    for (;;) {
        MPI_Test(&r, &done, MPI_STATUS_IGNORE);
        if (done) return;
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
}
#endif

Cluster& Cluster::instance() {
    static Cluster c;
    return c;
}

bool Cluster::built_with_mpi() const {
#ifdef MLT_HAVE_MPI
    return true;
#else
    return false;
#endif
}

void Cluster::init(int* argc, char*** argv) {
#ifdef MLT_HAVE_MPI
    // Only under a launcher: a plain `mlt render` stays one process and does
    // not touch MPI (its singleton start-up is slow and chatty).
    const char* launched[] = {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"};
    bool under = false;
    for (const char* v : launched) under |= std::getenv(v) != nullptr;
    if (!under) return;
    int provided = 0;
    MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
    mpi_ = true;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
#else
    (void)argc;
    (void)argv;
#endif
}

void Cluster::finalize() {
#ifdef MLT_HAVE_MPI
    if (mpi_) MPI_Finalize();
    mpi_ = false;
#endif
}

void Cluster::split(RenderSettings& st) const {
    if (!active()) return;
    st.seed = st.seed + 0x9E3779B1u * (uint32_t)rank_;
    if (st.spp > 0) st.spp = std::max(1, st.spp / size_ + (rank_ < st.spp % size_ ? 1 : 0));
    if (rank_ > 0) st.progress = false;
}

void Cluster::begin(bool logging, ErrorLog* log, double log_every, double time_limit, size_t image_floats,
                    ImageSaver* saver, double save_every) {
    logging_ = logging && active();
    log_ = rank_ == 0 ? log : nullptr;
    saver_ = rank_ == 0 ? saver : nullptr;
    time_limit_ = time_limit;
    floats_ = image_floats;
    // Steps every second, or as often as the error log writes rows.
    every_ = logging_ ? std::min(1.0, std::max(0.05, log_every)) : 1.0;
    next_ = every_;
    elapsed_ = 0;
    count_ = 0;
    steps_ = 0;
    save_steps_ = save_every > 0 && active() ? std::max(1L, std::lround(save_every / every_)) : 0;
}

bool Cluster::save_step() { return save_steps_ > 0 && ++steps_ % save_steps_ == 0; }

std::vector<int> Cluster::step(bool busy, bool stop, bool error) {
    std::vector<int> c(kControl, 0);
    c[kStop] = stop;
    c[kBusy] = busy;
    c[kError] = error ? size_ - rank_ : 0;
#ifdef MLT_HAVE_MPI
    MPI_Request r;
    MPI_Iallreduce(MPI_IN_PLACE, c.data(), kControl, MPI_INT, MPI_MAX, MPI_COMM_WORLD, &r);
    wait_for(r);
#endif
    return c;
}

std::string Cluster::agree_error(int from, const std::string& own) {
    char msg[512] = {0};
    if (rank_ == from) std::snprintf(msg, sizeof msg, "%s", own.c_str());
#ifdef MLT_HAVE_MPI
    MPI_Request r;
    MPI_Ibcast(msg, sizeof msg, MPI_CHAR, from, MPI_COMM_WORLD, &r);
    wait_for(r);
#endif
    error_ = "rank " + std::to_string(from) + ": " + msg;
    return error_;
}

void Cluster::merge_image(const std::vector<float>& img, double weight, std::vector<double>* out, double* wsum) {
    // Timed from after the control step, where the ranks met: the transfer
    // and the sum, not the wait for the other ranks' phase.
    auto t0 = std::chrono::steady_clock::now();
    std::vector<double> mine(floats_ + 1, 0.0);
    for (size_t i = 0; i < floats_ && i < img.size(); ++i) mine[i] = weight * img[i];
    mine[floats_] = weight;
    out->assign(floats_ + 1, 0.0);
#ifdef MLT_HAVE_MPI
    // Blocking: the ranks just met at the control step, and a non-blocking
    // reduce only progresses while MPI is called.
    MPI_Reduce(mine.data(), out->data(), (int)mine.size(), MPI_DOUBLE, MPI_SUM, 0, MPI_COMM_WORLD);
#else
    *out = mine;
#endif
    *wsum = (*out)[floats_];
    out->resize(floats_);
    merge_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    merge_bytes_ += (double)mine.size() * sizeof(double);
    ++merges_;
    if (*wsum > 0)
        for (double& v : *out) v /= *wsum;
}

unsigned long long Cluster::sum_count(unsigned long long mine) {
    unsigned long long total = mine;
#ifdef MLT_HAVE_MPI
    MPI_Request r;
    MPI_Ireduce(&mine, &total, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, 0, MPI_COMM_WORLD, &r);
    wait_for(r);
#endif
    return total;
}

void Cluster::log_step(const std::vector<float>& img, double weight, unsigned long long count, double elapsed,
                       bool row, bool save) {
    std::vector<double> merged;
    double wsum = 0;
    merge_image(img, weight, &merged, &wsum);
    unsigned long long total = sum_count(count);
    if (row && log_ && wsum > 0) log_->tick(elapsed, total, [&] { return std::vector<float>(merged.begin(), merged.end()); });
    if (save && saver_ && wsum > 0) saver_->write(std::vector<float>(merged.begin(), merged.end()));
}

bool Cluster::poll(double elapsed, const std::function<std::vector<float>()>& image, double weight,
                   unsigned long long count) {
    if (!active()) return false;
    elapsed_ = elapsed;
    count_ = count;
    if (elapsed < next_) return false;
    next_ = elapsed + every_;
    if (!error_.empty()) return true;
    bool stop = interrupt_flag().load() || (time_limit_ > 0 && elapsed >= time_limit_);
    std::vector<int> c = step(true, stop, false);
    if (c[kError]) {
        // Another rank failed: take its message, stop; finish() reports it.
        agree_error(size_ - c[kError], "");
        return true;
    }
    bool save = save_step();
    if (logging_ || save) log_step(weight > 0 ? image() : std::vector<float>(), weight, count, elapsed, logging_, save);
    return c[kStop] != 0;
}

void Cluster::finish(RenderStats& rs, std::vector<float>& image) {
    if (!active()) return;
    if (!error_.empty()) throw InputError(error_);
    const bool failed = !rs.error.empty();
    // Step on (with this rank's final image for the log) until no rank renders.
    for (;;) {
        std::vector<int> c = step(false, interrupt_flag().load(), failed);
        if (c[kError]) throw InputError(agree_error(size_ - c[kError], rs.error));
        bool save = save_step();
        if (logging_ || save) log_step(image, rs.uniform_samples, count_, elapsed_, false, save);  // the final row comes below
        if (!c[kBusy]) break;
        std::this_thread::sleep_for(std::chrono::duration<double>(std::min(every_, 0.25)));
    }
    // The merged image: the ranks' images weighted by their uniform samples.
    std::vector<double> merged;
    double wsum = 0;
    merge_image(image, rs.uniform_samples, &merged, &wsum);
    // Per-rank figures, gathered at rank 0: samples, uniform samples, seconds, rays.
    double mine[5] = {(double)rs.samples, rs.uniform_samples, rs.seconds, (double)rs.rays, merge_seconds_ / merges_};
    std::vector<double> all(5 * (size_t)size_, 0.0);
    int interrupted = rs.interrupted ? 1 : 0;
#ifdef MLT_HAVE_MPI
    MPI_Request r[2];
    MPI_Igather(mine, 5, MPI_DOUBLE, all.data(), 5, MPI_DOUBLE, 0, MPI_COMM_WORLD, &r[0]);
    MPI_Iallreduce(MPI_IN_PLACE, &interrupted, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD, &r[1]);
    wait_for(r[0]);
    wait_for(r[1]);
#else
    std::copy(mine, mine + 5, all.begin());
#endif
    if (rank_ != 0) return;
    image.assign(merged.begin(), merged.end());
    unsigned long long samples = 0, rays = 0;
    double uniform = 0, seconds = 0;
    std::ostringstream o;
    o << ",\n  \"ranks\": [";
    for (int r = 0; r < size_; ++r) {
        const double* q = &all[5 * (size_t)r];
        samples += (unsigned long long)q[0];
        uniform += q[1];
        seconds = std::max(seconds, q[2]);
        rays += (unsigned long long)q[3];
        o << (r ? ", " : "") << "{\"rank\": " << r << ", \"samples\": " << (unsigned long long)q[0]
          << ", \"uniform_samples\": " << q[1] << ", \"seconds\": " << q[2] << ", \"rays\": " << (unsigned long long)q[3]
          << ", \"weight\": " << (wsum > 0 ? q[1] / wsum : 0.0) << ", \"seconds_per_merge\": " << q[4] << "}";
    }
    o << "],\n  \"merge\": {\"merges\": " << merges_ << ", \"bytes_per_rank\": " << merge_bytes_ / merges_
      << ", \"steps_every_seconds\": " << every_ << "}";
    rs.samples = samples;
    rs.rays = rays;
    rs.uniform_samples = uniform;
    rs.seconds = seconds;
    rs.interrupted = interrupted != 0;
    rs.extra_json += o.str();
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "%d ranks merged (images weighted by their uniform samples): %d image merges of %.3g bytes per rank, "
                  "%.3g s each on rank 0\n",
                  size_, merges_, merge_bytes_ / merges_, merge_seconds_ / merges_);
    rs.extra_text += buf;
    if (logging_ && log_) log_->tick(seconds, samples, [&] { return image; }, true);
}

std::string Cluster::fail(const std::string& message) {
    if (!active()) return message;
    // An error the ranks already agreed on (from poll or finish) needs no step.
    if (error_.empty()) {
        std::vector<int> c = step(false, true, true);
        agree_error(size_ - c[kError], message);
    }
    return rank_ == 0 ? error_ : "";
}

}  // namespace mlt
