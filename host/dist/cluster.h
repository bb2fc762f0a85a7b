// cluster.h: one render over several processes (MPI ranks: `mpirun -np N
// mlt render ...`, the same command line as without MPI). Each rank renders
// with its own devices and seed; ranks meet at steps (every second, and as
// often as the error log needs) where they agree on stopping and, with an
// error log, rank 0 gathers the merged image. At the end the ranks' images
// are averaged with weights of their uniform samples (RenderStats::
// uniform_samples: what each image's noise and normalisation rest on), so
// the merged image is the pooled estimate; only rank 0 writes it, logs and
// prints progress. Without MPI, or run without mpirun, it is one process
// and nothing here does anything. The protocol is in cluster.cpp.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "render.h"

namespace mlt {

class ErrorLog;
struct RenderSettings;

class Cluster : public RenderPeers {
public:
    static Cluster& instance();
    // MPI_Init when the process was started by an MPI launcher; call first.
    void init(int* argc, char*** argv);
    void finalize();
    int rank() const { return rank_; }
    int size() const { return size_; }
    bool active() const { return size_ > 1; }
    bool built_with_mpi() const;

    // This rank's share of a render: its seed and sample budget.
    void split(RenderSettings& st) const;
    // Before the render, on every rank: whether the render logs its error
    // (then rank 0 passes its log, the others null; their steps gather the
    // merged image for it), the time limit, and the image's size in floats.
    // With save_every > 0 (--save-every, the same on every rank) the steps nearest each save_every
    // seconds also merge the images, and rank 0 writes them through `saver` (null elsewhere).
    void begin(bool logging, ErrorLog* log, double log_every, double time_limit, size_t image_floats,
               ImageSaver* saver = nullptr, double save_every = 0);
    // From the render loops (RenderPeers).
    bool poll(double elapsed, const std::function<std::vector<float>()>& image, double weight,
              unsigned long long count) override;
    // After the local render: steps on until every rank is done, then merges
    // stats and images into rank 0's (`image`, `rs` are replaced there). If
    // any rank failed (its rs.error, or a step saw one), throws
    // InputError("rank R: ...") on every rank.
    void finish(RenderStats& rs, std::vector<float>& image);
    // A failure outside a render on this rank (its scene or device, an
    // exception): joins the others' next step with it, so every rank ends
    // with the one-line error. Returns the message to print (rank 0) or "".
    std::string fail(const std::string& message);

private:
    enum { kStop = 0, kBusy = 1, kError = 2, kControl = 3 };
    // One step: returns the control word reduced over the ranks.
    std::vector<int> step(bool busy, bool stop, bool error);
    // After a step that saw an error: rank `from` sends its message (own);
    // returns "rank R: message", also kept in error_.
    std::string agree_error(int from, const std::string& own);
    void merge_image(const std::vector<float>& img, double weight, std::vector<double>* out, double* wsum);
    unsigned long long sum_count(unsigned long long mine);
    // With an error log, every step merges the ranks' images and counts at
    // rank 0, which writes a row of the merged image if `row`.
    void log_step(const std::vector<float>& img, double weight, unsigned long long count, double elapsed, bool row,
                  bool save = false);
    bool save_step();  // this step saves (every rank counts the same steps)
    int rank_ = 0, size_ = 1;
    bool mpi_ = false;
    ErrorLog* log_ = nullptr;
    bool logging_ = false;
    ImageSaver* saver_ = nullptr;
    long save_steps_ = 0, steps_ = 0;  // save every save_steps_ steps (0: never)
    std::string error_;  // the error the ranks agreed on
    double time_limit_ = 0, every_ = 1.0, next_ = 0, elapsed_ = 0;
    size_t floats_ = 0;
    unsigned long long count_ = 0;
    double merge_seconds_ = 0, merge_bytes_ = 0;  // image merges: time and bytes sent by this rank
    int merges_ = 0;
};

}  // namespace mlt
