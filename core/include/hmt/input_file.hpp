#pragma once
// Reading an input file whole, with the checks every reader shares: the path exists, is a
// regular file (not a directory, a FIFO or a device such as /dev/zero, which would hang or
// fill memory), and is no larger than a limit, refused with its size before it is read.
#include <cstdint>
#include <string>

namespace hmt {

// false with `why` one line naming the path, e.g.
//   "out: is a directory, not a problem file"
//   "big.csv: 3.2 GB is more than the 1.0 GB allowed for a map file"
bool read_input_file(const std::string& path, const std::string& what, std::uintmax_t max_bytes, std::string& text,
                     std::string& why);

// The memory the machine can give now (Linux MemAvailable) [bytes]; 0 if unknown.
std::uintmax_t available_memory();

// What one run may hold [bytes]: HMT_MEMORY_LIMIT_MB if set, else 80 % of available_memory()
// (4 GiB if unknown). The commands and the Python module refuse an output larger than this
// before they compute it.
std::uintmax_t memory_budget();

// "1.5 GB", "320 MB", "12 kB".
std::string bytes_text(double bytes);

}  // namespace hmt
