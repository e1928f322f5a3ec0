// Access to protocol/golden_vectors.json (the single source of truth for protocol v1 bytes).
#ifndef IMUSCOPE_TEST_GOLDEN_H
#define IMUSCOPE_TEST_GOLDEN_H

#include <string>
#include <vector>

#include "json_mini.h"

inline const json::Value& golden() {
  static const json::Value doc = json::load(GOLDEN_VECTORS_PATH);
  return doc;
}

inline std::vector<const json::Value*> golden_cases(const std::string& kind) {
  std::vector<const json::Value*> out;
  for (const json::Value& c : golden()["cases"].arr)
    if (c["kind"].str == kind) out.push_back(&c);
  return out;
}

inline const json::Value& golden_case(const std::string& name) {
  for (const json::Value& c : golden()["cases"].arr)
    if (c["name"].str == name) return c;
  throw std::runtime_error("no golden case " + name);
}

#endif
