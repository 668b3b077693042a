// Setters of Basis Universal compressor parameters that the `basis-universal-sys` wrapper
// (vendor/encoding_wrapper.cpp of that crate) does not expose. Compiled by build.rs against
// the very headers that crate compiles its copy of Basis Universal with, so the layout of
// `basisu::basis_compressor_params` is the one the linked library uses.
#include "basis_universal/encoder/basisu_comp.h"

extern "C" {
// The wrapper's own handle type (encoding_wrapper.cpp): a pointer to the parameters.
struct CompressorParams {
    basisu::basis_compressor_params *pParams;
};

// ETC1S encoding speed vs. quality (basisu -comp_level), 0 to 6.
void pamip_basisu_set_compression_level(CompressorParams *p, int level) {
    p->pParams->m_compression_level = level;
}

// UASTC RDO dictionary size in bytes (basisu -uastc_rdo_d), 64 to 65536.
void pamip_basisu_set_rdo_uastc_dict_size(CompressorParams *p, int size) {
    p->pParams->m_rdo_uastc_dict_size = size;
}

// Whether UASTC RDO splits each level into min(4, threads) independently optimised parts
// (basisu -uastc_rdo_m turns it off).
void pamip_basisu_set_rdo_uastc_multithreading(CompressorParams *p, bool on) {
    p->pParams->m_rdo_uastc_multithreading = on;
}

// sizeof(basisu::basis_compressor_params) as these headers define it.
size_t pamip_basisu_params_size(void) { return sizeof(basisu::basis_compressor_params); }
}

// ---------------------------------------------------------------------------------------------
// A compressor's deletion without the job pool's lost wake-up.
//
// `basisu::job_pool::~job_pool` (basisu_enc.cpp, 1.16) sets its kill flag without holding the
// pool's mutex, then notifies the workers and joins them. A worker that has just tested the
// wait predicate (flag still false) but not yet blocked misses that notification and sleeps
// for ever, and the join with it: an encode that never returns (seen as a hung `pamip batch`
// on 2 cores, with 4 encoder threads). Setting the flag under the mutex first closes the
// window: a worker then either sees the flag or is already waiting when the notification
// comes. The members are private; explicit template instantiation may name them (the access
// rules do not apply to its arguments), which is how the pointers-to-member below are taken.
#include <atomic>
#include <condition_variable>
#include <mutex>

namespace {
template <typename Tag, typename Tag::type M> struct Member {
    friend typename Tag::type member(Tag) { return M; }
};
struct PoolMutex {
    typedef std::mutex basisu::job_pool::*type;
    friend type member(PoolMutex);
};
struct PoolKill {
    typedef std::atomic<bool> basisu::job_pool::*type;
    friend type member(PoolKill);
};
struct PoolHasWork {
    typedef std::condition_variable basisu::job_pool::*type;
    friend type member(PoolHasWork);
};
template struct Member<PoolMutex, &basisu::job_pool::m_mutex>;
template struct Member<PoolKill, &basisu::job_pool::m_kill_flag>;
template struct Member<PoolHasWork, &basisu::job_pool::m_has_work>;
} // namespace

extern "C" {
// The wrapper's compressor handle (encoding_wrapper.cpp): the compressor and its own pool.
struct Compressor {
    basisu::basis_compressor *pCompressor;
    basisu::job_pool *pJobPool;
};

// What the wrapper's `compressor_delete` does, with the pool stopped safely first.
void pamip_basisu_compressor_delete(Compressor *c) {
    delete c->pCompressor;
    basisu::job_pool *pool = c->pJobPool;
    {
        std::lock_guard<std::mutex> lock(pool->*member(PoolMutex()));
        (pool->*member(PoolKill())) = true;
    }
    (pool->*member(PoolHasWork())).notify_all();
    delete pool;
    delete c;
}
}
