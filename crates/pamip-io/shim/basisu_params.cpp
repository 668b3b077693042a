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
