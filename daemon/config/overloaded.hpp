#pragma once
// A visitor from lambdas for std::visit over the schema's field bindings.

namespace cmn::config_detail {

template <class... F>
struct Overloaded : F... {
  using F::operator()...;
};
// Clang 14 (the fuzz build) has no class template argument deduction for aggregates yet.
template <class... F>
Overloaded(F...) -> Overloaded<F...>;

}  // namespace cmn::config_detail
