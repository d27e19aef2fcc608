#pragma once
// What a parameter struct's validate() says of one changed field: the message of the
// std::invalid_argument it throws, or "accepted". For tests that check each bad field is named.

#include <stdexcept>
#include <string>

namespace cmn::testing {

template <class Params, class Change>
std::string validate_message(Change change) {
  Params p;
  change(p);
  try {
    p.validate();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "accepted";
}

}  // namespace cmn::testing
