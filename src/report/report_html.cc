#include "report/report_html.h"

#include <algorithm>
#include <cctype>
#include <sstream>

#include "core/text.h"
#include "report/table.h"

namespace ortholab {
namespace {

// Inline Markdown to HTML: escapes, **bold** to <strong>, MarkdownEscape
// undone.
std::string InlineHtml(const std::string& md) {
  std::string out;
  bool open = false;
  size_t i = 0;
  while (i < md.size()) {
    if (md[i] == '\\' && i + 1 < md.size() && IsMarkdownEscaped(md[i + 1])) {
      out += HtmlEscape(std::string(1, md[i + 1]));  // MarkdownEscape's
      i += 2;
    } else if (md.compare(i, 2, "**") == 0 &&
               (open || md.find("**", i + 2) != std::string::npos)) {
      out += open ? "</strong>" : "<strong>";
      open = !open;
      i += 2;
    } else {
      out += HtmlEscape(std::string(1, md[i]));
      ++i;
    }
  }
  return out;
}

// Cells of one pipe-table row "| a | b \| c |".
std::vector<std::string> PipeCells(const std::string& line) {
  std::vector<std::string> cells;
  std::string t(Trim(line));
  if (!t.empty() && t.front() == '|') t.erase(0, 1);
  if (!t.empty() && t.back() == '|' &&
      !(t.size() > 1 && t[t.size() - 2] == '\\'))
    t.pop_back();
  std::string cell;
  for (size_t i = 0; i < t.size(); ++i) {
    if (t[i] == '\\' && i + 1 < t.size() && IsMarkdownEscaped(t[i + 1])) {
      cell += t.substr(i, 2);  // kept escaped for InlineHtml
      ++i;
    } else if (t[i] == '|') {
      cells.emplace_back(Trim(cell));
      cell.clear();
    } else {
      cell += t[i];
    }
  }
  cells.emplace_back(Trim(cell));
  return cells;
}

std::vector<std::string> Lines(const std::string& s) {
  std::vector<std::string> lines;
  std::istringstream in(s);
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

// Markdown with every heading moved down by `shift` levels.
std::string ShiftHeadings(const std::string& md, int shift) {
  std::string out;
  for (const std::string& line : Lines(md)) {
    if (!line.empty() && line.front() == '#') out += std::string(shift, '#');
    out += line + "\n";
  }
  return out;
}

bool IsTableLine(const std::string& line) {
  const std::string t(Trim(line));
  return !t.empty() && t.front() == '|';
}

// The page's style: compact tables, figures side by side, folded runs.
const char kStyle[] =
    "body{font-family:sans-serif;max-width:90em;margin:auto;padding:1em;"
    "line-height:1.35}\n"
    "table{border-collapse:collapse;margin:0.4em 0;font-size:90%}\n"
    "th,td{border:1px solid #ccc;padding:2px 6px;text-align:left;"
    "vertical-align:top}\n"
    "th{background:#eef;cursor:pointer;user-select:none}\n"
    "th[data-dir=asc]::after{content:' \\25B2'}\n"
    "th[data-dir=desc]::after{content:' \\25BC'}\n"
    "td.best{font-weight:bold;background:#e6f4e6}\n"
    "pre{background:#f6f6f6;padding:0.5em;overflow:auto;max-height:30em}\n"
    ".figs{display:flex;flex-wrap:wrap;gap:0.5em}\n"
    ".figs img{max-width:44em;width:100%;border:1px solid #ddd}\n"
    ".figs figure{margin:0;flex:1 1 30em;max-width:46em}\n"
    "details.run{border-left:3px solid #ccd;padding-left:0.6em;"
    "margin:0.3em 0}\n"
    "details>summary{cursor:pointer}\n"
    ".st-ok{color:#060}.st-bad{color:#a00;font-weight:bold}\n"
    "input.filter{margin:0.3em 0;width:20em}\n"
    // A wide table scrolls inside its box instead of running off the page.
    ".tablebox{max-width:100%;overflow-x:auto}\n"
    // One column of entries that wrap anywhere: a long sweep path breaks
    // inside its own line instead of running into its neighbour.
    "nav ul{padding-left:1.2em;margin:0.2em 0}\n"
    "nav li{overflow-wrap:anywhere;word-break:break-word}\n";

// Sorting by a header click (numbers by data-n, "-" last), a filter box per
// table, opening the folded run a link points to, and with ?selftest=1 a
// check of images, the table of contents and sorting written into
// <pre id="selftest"> (what tests/report_browser_test.py reads).
const char kScript[] = R"JS(
(function () {
  'use strict';
  var errors = [];
  window.addEventListener('error', function (e) {
    errors.push(String(e.message || e));
  });
  function key(td) {
    if (!td) return null;
    var n = td.getAttribute('data-n');
    if (n !== null && n !== '') return parseFloat(n);
    var t = td.textContent.trim();
    if (t === '' || t === '-') return null;
    var f = parseFloat(t);
    return /^[-+]?(\d|\.\d)/.test(t) && !isNaN(f) ? f : t.toLowerCase();
  }
  function compare(a, b) {
    if (a === null || b === null) return a === b ? 0 : (a === null ? 1 : -1);
    var an = typeof a === 'number', bn = typeof b === 'number';
    if (an && bn) return a - b;
    if (an !== bn) return an ? -1 : 1;
    return a < b ? -1 : (a > b ? 1 : 0);
  }
  function sortBy(table, col, dir) {
    var body = table.tBodies[0];
    if (!body) return;
    var rows = Array.prototype.slice.call(body.rows);
    rows.forEach(function (r, i) { r._i = i; });
    rows.sort(function (x, y) {
      var a = key(x.cells[col]), b = key(y.cells[col]);
      if (a === null || b === null) return compare(a, b) || x._i - y._i;
      return (dir === 'asc' ? compare(a, b) : compare(b, a)) || x._i - y._i;
    });
    rows.forEach(function (r) { body.appendChild(r); });
    var ths = table.tHead.rows[0].cells;
    for (var i = 0; i < ths.length; ++i) ths[i].removeAttribute('data-dir');
    ths[col].setAttribute('data-dir', dir);
  }
  function setUp(table) {
    if (!table.tHead) return;
    var ths = table.tHead.rows[0].cells;
    Array.prototype.forEach.call(ths, function (th, col) {
      th.title = th.title || 'click to sort';
      th.addEventListener('click', function () {
        sortBy(table, col, th.getAttribute('data-dir') === 'asc' ? 'desc' :
                                                                  'asc');
      });
    });
    var box = table.parentElement.previousElementSibling;
    if (box && box.classList.contains('filter')) {
      box.addEventListener('input', function () {
        var q = box.value.toLowerCase();
        Array.prototype.forEach.call(table.tBodies[0].rows, function (r) {
          r.style.display =
              r.textContent.toLowerCase().indexOf(q) >= 0 ? '' : 'none';
        });
      });
    }
  }
  function openTarget() {
    var id = decodeURIComponent(location.hash.slice(1));
    var el = id && document.getElementById(id);
    for (; el; el = el.parentElement) {
      if (el.tagName === 'DETAILS') el.open = true;
    }
  }
  // Pairs of table-of-contents entries whose boxes (one per line of a
  // wrapped link) intersect.
  function tocOverlaps() {
    var boxes = [];
    document.querySelectorAll('nav a').forEach(function (a, i) {
      Array.prototype.forEach.call(a.getClientRects(), function (r) {
        if (r.width > 0 && r.height > 0) boxes.push({i: i, r: r, a: a});
      });
    });
    var hits = [];
    for (var p = 0; p < boxes.length; ++p) {
      for (var q = p + 1; q < boxes.length; ++q) {
        var a = boxes[p], b = boxes[q];
        if (a.i === b.i) continue;
        if (a.r.left < b.r.right - 0.5 && b.r.left < a.r.right - 0.5 &&
            a.r.top < b.r.bottom - 0.5 && b.r.top < a.r.bottom - 0.5)
          hits.push([a.a.textContent, b.a.textContent]);
      }
    }
    return hits;
  }
  // The sections (h2) whose first figure is inside a closed <details>.
  function foldedFirstFigures() {
    var seen = {}, folded = [], heading = null;
    var all = document.body.querySelectorAll('h2, img');
    Array.prototype.forEach.call(all, function (el) {
      if (el.tagName === 'H2') {
        heading = el.textContent;
        return;
      }
      if (heading === null || seen[heading]) return;
      seen[heading] = true;
      if (el.closest('details:not([open])')) folded.push(heading);
    });
    return {sections: Object.keys(seen).length, folded: folded};
  }
  // Tables wider than their box, and tables that run past the page.
  function wideTables(out) {
    var page = document.documentElement.clientWidth;
    document.querySelectorAll('table').forEach(function (t) {
      var box = t.parentElement;
      if (t.offsetWidth === 0) return;
      var boxed = box.classList.contains('tablebox') &&
          /auto|scroll/.test(getComputedStyle(box).overflowX);
      if (boxed && t.scrollWidth > box.clientWidth + 1) ++out.wide_tables;
      var right = (boxed ? box : t).getBoundingClientRect().right;
      if (!boxed || right > page + 1) {
        out.tables_off_page.push(
            (t.tHead ? t.tHead.textContent : t.textContent).slice(0, 60));
      }
    });
  }
  function selfTest() {
    var out = {errors: errors, images: 0, broken: [], toc: 0,
               toc_missing: [], sorted: null, overlays: 0,
               overlays_broken: [], wide_tables: 0, tables_off_page: [],
               viewport_px: document.documentElement.clientWidth,
               toc_overlaps: tocOverlaps(),
               first_figures: foldedFirstFigures(),
               height_px: document.documentElement.scrollHeight};
    document.querySelectorAll('details').forEach(function (d) {
      d.open = true;
    });
    // Images in blocks that were folded may start loading only now.
    var tries = 0;
    (function wait() {
      var imgs = document.querySelectorAll('img');
      var pending = Array.prototype.some.call(imgs, function (i) {
        return !i.complete;
      });
      if (pending && ++tries < 100) {
        setTimeout(wait, 100);
        return;
      }
      finish(out, imgs);
    })();
  }
  function finish(out, imgs) {
    imgs.forEach(function (img) {
      ++out.images;
      var bad = !img.complete || img.naturalWidth === 0;
      if (bad) out.broken.push(img.getAttribute('src'));
      if (/(^|\/)compare_[^\/]*$/.test(img.getAttribute('src'))) {
        ++out.overlays;
        if (bad) out.overlays_broken.push(img.getAttribute('src'));
      }
    });
    wideTables(out);
    document.querySelectorAll('nav a[href^="#"]').forEach(function (a) {
      ++out.toc;
      var id = decodeURIComponent(a.getAttribute('href').slice(1));
      if (!document.getElementById(id)) out.toc_missing.push(id);
    });
    // The first column of numbers that is not in order yet: sort it both
    // ways and check the rows follow.
    var tables = document.querySelectorAll('table.sortable');
    for (var t = 0; t < tables.length && out.sorted === null; ++t) {
      var table = tables[t], body = table.tBodies[0];
      if (!body || body.rows.length < 3) continue;
      var cols = table.tHead.rows[0].cells.length;
      for (var c = 0; c < cols && out.sorted === null; ++c) {
        var vals = Array.prototype.map.call(body.rows, function (r) {
          return key(r.cells[c]);
        });
        var nums = vals.filter(function (v) { return typeof v === 'number'; });
        var inOrder = nums.every(function (v, i) {
          return i === 0 || nums[i - 1] <= v;
        });
        if (nums.length < 3 || inOrder) continue;
        var before = body.rows[0].textContent;
        table.tHead.rows[0].cells[c].click();
        var asc = Array.prototype.map.call(body.rows, function (r) {
          return key(r.cells[c]);
        }).filter(function (v) { return typeof v === 'number'; });
        var ok = asc.every(function (v, i) { return i === 0 || asc[i - 1] <= v; });
        var moved = before !== body.rows[0].textContent;
        table.tHead.rows[0].cells[c].click();
        var desc = Array.prototype.map.call(body.rows, function (r) {
          return key(r.cells[c]);
        }).filter(function (v) { return typeof v === 'number'; });
        ok = ok && desc.every(function (v, i) {
          return i === 0 || desc[i - 1] >= v;
        });
        out.sorted = {table: t, column: c, ok: ok,
                      moved: moved};
      }
    }
    out.height_open_px = document.documentElement.scrollHeight;
    var pre = document.createElement('pre');
    pre.id = 'selftest';
    pre.textContent = JSON.stringify(out);
    document.body.appendChild(pre);
  }
  document.querySelectorAll('table.sortable').forEach(setUp);
  window.addEventListener('hashchange', openTarget);
  openTarget();
  if (/[?&]selftest=1/.test(location.search)) {
    if (document.readyState === 'complete') selfTest();
    else window.addEventListener('load', selfTest);
  }
})();
)JS";

}  // namespace

std::string UrlPath(const std::string& path) {
  static const char kHex[] = "0123456789ABCDEF";
  std::string out;
  for (char ch : path) {
    const unsigned char c = static_cast<unsigned char>(ch);
    if (std::isalnum(c) || c == '-' || c == '.' || c == '_' || c == '~' ||
        c == '/') {
      out += ch;
    } else {
      out += '%';
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

std::string HtmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string MarkdownToHtml(const std::string& md, int shift) {
  std::string out;
  std::vector<std::string> lines = Lines(md);
  for (size_t i = 0; i < lines.size();) {
    const std::string line(Trim(lines[i]));
    if (line.empty()) {
      ++i;
    } else if (line.front() == '|') {
      out += "<div class=\"tablebox\"><table class=\"sortable\">\n";
      bool header = true;
      for (; i < lines.size() && IsTableLine(lines[i]); ++i) {
        std::vector<std::string> cells = PipeCells(lines[i]);
        bool rule = true;
        for (const auto& c : cells) {
          if (c.find_first_not_of("-: ") != std::string::npos) rule = false;
        }
        if (rule) continue;
        out += header ? "<thead><tr>" : "<tr>";
        for (const auto& c : cells) {
          const char* tag = header ? "th" : "td";
          out +=
              std::string("<") + tag + ">" + InlineHtml(c) + "</" + tag + ">";
        }
        out += header ? "</tr></thead>\n<tbody>\n" : "</tr>\n";
        header = false;
      }
      out += header ? "</table></div>\n" : "</tbody></table></div>\n";
    } else if (line.front() == '#') {
      size_t level = line.find_first_not_of('#');
      if (level == std::string::npos) level = line.size();
      const std::string h =
          std::to_string(std::min(6, static_cast<int>(level) + shift));
      out += "<h" + h + ">" +
             InlineHtml(std::string(Trim(line.substr(level)))) + "</h" + h +
             ">\n";
      ++i;
    } else {
      std::string text;
      for (; i < lines.size() && !Trim(lines[i]).empty() &&
             !IsTableLine(lines[i]) && Trim(lines[i]).front() != '#';
           ++i) {
        if (!text.empty()) text += " ";
        text += Trim(lines[i]);
      }
      out += "<p>" + InlineHtml(text) + "</p>\n";
    }
  }
  return out;
}

std::string AnchorId(const std::string& prefix, const std::string& text) {
  std::string id = prefix;
  for (char c : text) {
    const bool keep =
        std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_';
    id += keep ? c : '-';
  }
  return prefix.empty() ? id : prefix + "-" + id.substr(prefix.size());
}

void ReportPage::Heading(int level, const std::string& text,
                         const std::string& id) {
  if (!id.empty()) toc_.push_back({level, id, text});
  if (Html()) {
    const std::string h = std::to_string(level);
    out_ += "<h" + h + (id.empty() ? "" : " id=\"" + HtmlEscape(id) + "\"") +
            ">" + HtmlEscape(text) + "</h" + h + ">\n";
  } else {
    if (!id.empty()) out_ += "<a id=\"" + id + "\"></a>\n\n";
    out_ += std::string(level, '#') + " " + MarkdownEscape(text) + "\n\n";
  }
}

void ReportPage::Paragraph(const std::string& text) {
  out_ += Html() ? "<p>" + HtmlEscape(text) + "</p>\n"
                 : MarkdownEscape(text) + "\n\n";
}

void ReportPage::Markdown(const std::string& md, int shift) {
  if (Html()) {
    out_ += MarkdownToHtml(md, shift);
    return;
  }
  out_ += ShiftHeadings(md, shift);
  if (!md.empty() && md.back() != '\n') out_ += "\n";
  out_ += "\n";
}

void ReportPage::Table(const std::vector<std::string>& header,
                       const std::vector<std::vector<TableCell>>& rows,
                       bool filter) {
  if (!Html()) {
    std::vector<std::vector<std::string>> text;
    for (const auto& row : rows) {
      text.emplace_back();
      for (const TableCell& c : row) {
        const std::string t = c.text.empty() ? "-" : c.text;
        text.back().push_back(c.best ? "**" + t + "**" : t);
      }
    }
    out_ += MarkdownTable(header, text) + "\n";
    return;
  }
  if (filter) {
    out_ +=
        "<input class=\"filter\" type=\"search\" placeholder=\"filter "
        "rows\">\n";
  }
  out_ += "<div class=\"tablebox\"><table class=\"sortable\">\n<thead><tr>";
  for (const std::string& h : header) out_ += "<th>" + HtmlEscape(h) + "</th>";
  out_ += "</tr></thead>\n<tbody>\n";
  for (const auto& row : rows) {
    out_ += "<tr>";
    for (const TableCell& c : row) {
      out_ += "<td";
      if (c.number)
        out_ += " data-n=\"" + FormatNumber(*c.number, kTableDigits) + "\"";
      if (c.best) out_ += " class=\"best\"";
      if (!c.title.empty()) out_ += " title=\"" + HtmlEscape(c.title) + "\"";
      out_ += ">";
      const std::string t = HtmlEscape(c.text.empty() ? "-" : c.text);
      out_ += c.href.empty()
                  ? t
                  : "<a href=\"" + HtmlEscape(c.href) + "\">" + t + "</a>";
      out_ += "</td>";
    }
    out_ += "</tr>\n";
  }
  out_ += "</tbody></table></div>\n";
}

void ReportPage::BeginDetails(const std::string& summary, const std::string& id,
                              bool open) {
  if (Html()) {
    out_ += "<details class=\"run\"" +
            (id.empty() ? std::string() : " id=\"" + HtmlEscape(id) + "\"") +
            (open ? " open" : "") + "><summary>" + HtmlEscape(summary) +
            "</summary>\n";
  } else {
    if (!id.empty()) out_ += "<a id=\"" + id + "\"></a>\n\n";
    out_ += "**" + MarkdownEscape(summary) + "**\n\n";
  }
}

void ReportPage::EndDetails() {
  if (Html()) out_ += "</details>\n";
}

void ReportPage::CollapsedJson(const std::string& summary,
                               const std::string& json) {
  if (Html()) {
    out_ += "<details><summary>" + HtmlEscape(summary) + "</summary><pre>" +
            HtmlEscape(json) + "</pre></details>\n";
  } else {
    // A fence longer than any run of backticks in the JSON, so it cannot
    // close early.
    size_t run = 0, longest = 0;
    for (char c : json)
      longest = std::max(longest, run = c == '`' ? run + 1 : 0);
    const std::string fence(std::max<size_t>(3, longest + 1), '`');
    out_ += MarkdownEscape(summary) + ":\n\n" + fence + "json\n" + json;
    if (!json.empty() && json.back() != '\n') out_ += "\n";
    out_ += fence + "\n\n";
  }
}

void ReportPage::Image(const std::string& src, const std::string& alt,
                       const std::string& title) {
  if (Html()) {
    out_ += "<figure><a href=\"" + HtmlEscape(src) + "\"><img src=\"" +
            HtmlEscape(src) + "\" alt=\"" + HtmlEscape(alt) + "\" title=\"" +
            HtmlEscape(title.empty() ? alt : title) + "\"></a><figcaption>" +
            HtmlEscape(alt) + "</figcaption></figure>\n";
  } else {
    out_ += "![" + MarkdownEscape(alt) + "](" + src + ")\n\n";
  }
}

std::string ReportPage::Assemble(const std::string& title,
                                 const std::string& note) const {
  std::string out;
  if (Html()) {
    out +=
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta "
        "charset=\"utf-8\">\n<title>" +
        HtmlEscape(title) + "</title>\n<style>\n" + kStyle +
        "</style>\n</head>\n<body>\n<h1>" + HtmlEscape(title) + "</h1>\n<p>" +
        HtmlEscape(note) + "</p>\n";
    out += "<nav id=\"toc\"><h2>Contents</h2>\n<ul>\n";
    int depth = 2;
    bool first = true;
    for (const TocEntry& e : toc_) {
      const int level = std::max(2, std::min(3, e.level));
      if (!first) {
        if (level > depth) {
          out += "\n<ul>\n";
        } else {
          out += "</li>\n";
          if (level < depth) out += "</ul></li>\n";
        }
      }
      out += "<li><a href=\"#" + HtmlEscape(e.id) + "\">" + HtmlEscape(e.text) +
             "</a>";
      depth = level;
      first = false;
    }
    if (!first) out += depth > 2 ? "</li>\n</ul></li>\n" : "</li>\n";
    out += "</ul>\n</nav>\n";
    out += out_;
    out += std::string("<script>") + kScript + "</script>\n</body>\n</html>\n";
    return out;
  }
  out += "# " + MarkdownEscape(title) + "\n\n" + MarkdownEscape(note) +
         "\n\n## Contents\n\n";
  for (const TocEntry& e : toc_) {
    out += std::string(e.level > 2 ? 2 : 0, ' ') + "- [" +
           MarkdownEscape(e.text) + "](#" + e.id + ")\n";
  }
  out += "\n" + out_;
  return out;
}

}  // namespace ortholab
