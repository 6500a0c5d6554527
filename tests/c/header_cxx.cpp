// header_cxx.cpp: morphwatt.h must be clean C++ (compiled with -std=c++17
// -Wall -Wextra -Werror -pedantic), as wasmtime checks its C headers. The
// header is included twice on purpose. Built and run by tests/c/CMakeLists.txt
// (c_header_cxx17 compiles it alone, c_header_cxx_run links and runs it).
#include "morphwatt.h"
#include "morphwatt.h"

#include <cstddef>
#include <cstdint>
#include <type_traits>

static_assert(sizeof(MwStatus) == sizeof(std::uint32_t), "MwStatus crosses as uint32_t");
static_assert(std::is_same<std::underlying_type<MwStatus>::type, std::uint32_t>::value,
              "MwStatus is a uint32_t enum in C++");
static_assert(std::is_same<std::underlying_type<MwFormat>::type, std::uint32_t>::value,
              "MwFormat is a uint32_t enum in C++");
static_assert(std::is_standard_layout<MwValidation>::value && std::is_trivially_copyable<MwValidation>::value,
              "MwValidation is plain data");
static_assert(std::is_standard_layout<MwMeasures>::value && std::is_trivially_copyable<MwMeasures>::value,
              "MwMeasures is plain data");
static_assert(MW_OK == 0 && MW_ERR_INTERNAL == 10, "status numbers are fixed");
static_assert(MW_FORMAT_AUTO == 0 && MW_FORMAT_OFF == 4, "format numbers are fixed");
static_assert(MW_ABI_VERSION >= 1, "MW_ABI_VERSION is a constant expression");

int main()
{
    if (mw_abi_version() != MW_ABI_VERSION)
        return 1;
    const double xyz[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const std::uint32_t tri[3] = {0, 1, 2};
    MwMesh *m = nullptr;
    if (mw_mesh_from_buffers(xyz, 9, tri, 3, 0, &m) != MW_OK)
        return 2;
    std::size_t n = 0;
    const MwStatus st = mw_mesh_vertex_count(m, &n);
    mw_mesh_free(m);
    return (st == MW_OK && n == 3 && mw_last_error()[0] == '\0') ? 0 : 3;
}
