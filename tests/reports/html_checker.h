// A strict well-formedness check of the HTML softmpc writes: a doctype, then elements whose tags
// balance and nest (void elements need no end tag, style/script hold raw text), attribute values
// in double quotes, every '&' an entity and every '<' a tag. Collects the href and src values.
// Stricter than HTML5 in places (unquoted attributes are refused), never laxer in what it checks.
#pragma once

#include <cctype>
#include <set>
#include <string>
#include <vector>

namespace softmpc::testing {

struct HtmlCheck {
  bool ok = true;
  std::string problem;
  std::vector<std::string> links;  ///< href and src values, entities decoded
};

inline HtmlCheck CheckHtml(const std::string& html) {
  HtmlCheck r;
  auto fail = [&](std::size_t at, const std::string& why) {
    if (r.ok) {
      r.ok = false;
      r.problem = "at byte " + std::to_string(at) + ": " + why + " near '" +
                  html.substr(at > 20 ? at - 20 : 0, 60) + "'";
    }
  };
  static const std::set<std::string> kVoid = {"area", "base", "br",   "col",   "embed",
                                              "hr",   "img",  "input", "link", "meta",
                                              "source", "track", "wbr"};
  auto lower = [](std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
  };
  // An entity at i ('&'): &name; &#123; &#x1f;. Returns its length, 0 if none.
  auto entity = [&](std::size_t i) -> std::size_t {
    std::size_t j = i + 1;
    if (j < html.size() && html[j] == '#') {
      ++j;
      const bool hex = j < html.size() && (html[j] == 'x' || html[j] == 'X');
      if (hex) ++j;
      const std::size_t start = j;
      while (j < html.size() && (hex ? std::isxdigit(static_cast<unsigned char>(html[j]))
                                     : std::isdigit(static_cast<unsigned char>(html[j]))))
        ++j;
      if (j == start) return 0;
    } else {
      const std::size_t start = j;
      while (j < html.size() && std::isalnum(static_cast<unsigned char>(html[j]))) ++j;
      if (j == start) return 0;
    }
    return j < html.size() && html[j] == ';' ? j + 1 - i : 0;
  };
  auto decode = [](std::string v) {
    const std::pair<const char*, const char*> ents[] = {
        {"&lt;", "<"}, {"&gt;", ">"}, {"&quot;", "\""}, {"&#39;", "'"}, {"&amp;", "&"}};
    for (const auto& [from, to] : ents) {
      for (std::size_t p; (p = v.find(from)) != std::string::npos;) v.replace(p, std::string(from).size(), to);
    }
    return v;
  };
  std::size_t i = 0;
  while (i < html.size() && std::isspace(static_cast<unsigned char>(html[i]))) ++i;
  if (lower(html.substr(i, 15)) != "<!doctype html>") {
    fail(i, "no <!DOCTYPE html>");
    return r;
  }
  i += 15;
  std::vector<std::string> stack;
  bool seen_root = false;
  while (i < html.size() && r.ok) {
    const char c = html[i];
    if (c == '&') {
      const std::size_t n = entity(i);
      if (!n) fail(i, "'&' that is not an entity");
      i += n ? n : 1;
      continue;
    }
    if (c != '<') {
      if (!std::isspace(static_cast<unsigned char>(c)) && stack.empty())
        fail(i, "text outside the root element");
      ++i;
      continue;
    }
    if (html.compare(i, 4, "<!--") == 0) {
      const std::size_t end = html.find("-->", i + 4);
      if (end == std::string::npos) fail(i, "unterminated comment");
      i = end == std::string::npos ? html.size() : end + 3;
      continue;
    }
    const bool closing = i + 1 < html.size() && html[i + 1] == '/';
    std::size_t j = i + (closing ? 2 : 1);
    const std::size_t name_start = j;
    while (j < html.size() && (std::isalnum(static_cast<unsigned char>(html[j])) || html[j] == '-'))
      ++j;
    const std::string name = lower(html.substr(name_start, j - name_start));
    if (name.empty() || !std::isalpha(static_cast<unsigned char>(name[0]))) {
      fail(i, "'<' that does not start a tag");
      break;
    }
    if (closing) {
      while (j < html.size() && std::isspace(static_cast<unsigned char>(html[j]))) ++j;
      if (j >= html.size() || html[j] != '>') {
        fail(i, "malformed end tag");
        break;
      }
      if (stack.empty() || stack.back() != name) {
        fail(i, "end tag </" + name + "> does not close " +
                    (stack.empty() ? std::string("anything") : "<" + stack.back() + ">"));
        break;
      }
      stack.pop_back();
      i = j + 1;
      continue;
    }
    // Attributes: name or name="value".
    bool self_closed = false;
    while (r.ok) {
      while (j < html.size() && std::isspace(static_cast<unsigned char>(html[j]))) ++j;
      if (j >= html.size()) {
        fail(i, "unterminated tag");
        break;
      }
      if (html[j] == '>') break;
      if (html.compare(j, 2, "/>") == 0) {
        self_closed = true;
        ++j;
        break;
      }
      const std::size_t a = j;
      while (j < html.size() && (std::isalnum(static_cast<unsigned char>(html[j])) ||
                                 html[j] == '-' || html[j] == '_' || html[j] == ':'))
        ++j;
      if (j == a) {
        fail(j, "bad attribute in <" + name + ">");
        break;
      }
      const std::string attr = lower(html.substr(a, j - a));
      if (j < html.size() && html[j] == '=') {
        ++j;
        if (j >= html.size() || html[j] != '"') {
          fail(j, "attribute " + attr + " value not in double quotes");
          break;
        }
        const std::size_t end = html.find('"', j + 1);
        if (end == std::string::npos) {
          fail(j, "unterminated attribute value");
          break;
        }
        const std::string value = html.substr(j + 1, end - j - 1);
        for (std::size_t k = 0; k < value.size(); ++k) {
          if (value[k] == '<') fail(j + 1 + k, "'<' in an attribute value");
          if (value[k] == '&' && !entity(j + 1 + k)) fail(j + 1 + k, "'&' in a value, not an entity");
        }
        if (attr == "href" || attr == "src") r.links.push_back(decode(value));
        j = end + 1;
      }
    }
    if (!r.ok) break;
    if (self_closed && !kVoid.count(name)) {
      fail(i, "<" + name + "/> is not a void element");
      break;
    }
    if (stack.empty()) {
      if (seen_root || name != "html") {
        fail(i, "the root element must be one <html>");
        break;
      }
      seen_root = true;
    }
    i = j + 1;
    if (kVoid.count(name)) continue;
    if (name == "style" || name == "script") {
      const std::size_t end = lower(html).find("</" + name, i);
      if (end == std::string::npos) {
        fail(i, "unterminated <" + name + ">");
        break;
      }
      i = end;
    }
    stack.push_back(name);
  }
  if (r.ok && !stack.empty()) fail(html.size(), "unclosed <" + stack.back() + ">");
  if (r.ok && !seen_root) fail(0, "no <html> element");
  return r;
}

}  // namespace softmpc::testing
