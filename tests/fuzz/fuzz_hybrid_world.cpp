// fuzzHybridWorld (fuzz_entries.h): the API driver on the fuzzer's bytes, replayed once.
#include "fuzz_entries.h"

#include "api_driver.h"

#include <string>

namespace chimera::fuzz {

void fuzzHybridWorld(const std::uint8_t* data, std::size_t size) {
  ByteSource first(data, size), again(data, size);
  const SequenceResult a = runApiSequence(first, 200, true);
  const SequenceResult b = runApiSequence(again, 200, false);
  if (a.finalHash != b.finalHash || a.calls != b.calls)
    throw PropertyViolation("replaying the same " + std::to_string(a.calls) +
                            " calls gave another stateHash");
}

}  // namespace chimera::fuzz
