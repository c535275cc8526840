#pragma once
// Checks shared by the model config readers (config.cpp, transformer.cpp).
#include <nlohmann/json.hpp>

namespace mapprior {

// Whether every number in v (a number, or a list of them) is a whole number that fits an int.
// nlohmann's get<int>() just casts: 1e10 is undefined behaviour, 4294967488 wraps to 192 and
// 5.8 truncates to 5. A value that is not a number passes: get<T>() reports the wrong type.
bool json_whole_ints(const nlohmann::json& v);

}  // namespace mapprior
