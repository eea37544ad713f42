// The building blocks of `ortholab report`'s page in either format: escaped
// text, headings with anchors (collected for the table of contents), tables
// whose cells carry a sort key, a best mark and a hover title, folded
// blocks, images, and the inline style and script that make the HTML page
// sortable, filterable and self-checking with no network (docs/report.md).
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "report/report_page.h"

namespace ortholab {

std::string HtmlEscape(const std::string& s);

// A relative path as a URL path: every byte but letters, digits, "-._~" and
// '/' percent-encoded ("a#1/r%.json" -> "a%231/r%25.json"), so '#', '?' and
// '%' in a run's name reach the browser as part of the file name.
std::string UrlPath(const std::string& path);

// Markdown of the kind the table functions print (headings, paragraphs, pipe
// tables, **bold**) as HTML, headings moved down by `shift` levels; tables
// are sortable.
std::string MarkdownToHtml(const std::string& md, int shift);

// An HTML id from any text: letters, digits, '-' and '_' kept, anything else
// a '-'; prefixed, so "run" + "paper_a/t1" gives "run-paper_a-t1".
std::string AnchorId(const std::string& prefix, const std::string& text);

struct TableCell {
  TableCell() = default;
  TableCell(std::string t) : text(std::move(t)) {}  // NOLINT: implicit
  std::string text;
  std::optional<double> number;  // sort key (and what "best" compares)
  bool best = false;             // bold, with the title "best in ..."
  std::string title;             // hover text
  std::string href;              // a link around the text
};

struct TocEntry {
  int level = 2;
  std::string id, text;
};

class ReportPage {
 public:
  explicit ReportPage(ReportFormat format) : format_(format) {}

  // A heading; a non-empty id makes it a table-of-contents entry.
  void Heading(int level, const std::string& text, const std::string& id = "");
  void Paragraph(const std::string& text);
  // Markdown from the table functions; headings moved down by `shift`.
  void Markdown(const std::string& md, int shift);
  // A sortable table (with a filter box when `filter`).
  void Table(const std::vector<std::string>& header,
             const std::vector<std::vector<TableCell>>& rows, bool filter);
  // A folded block: HTML <details>, Markdown a bold summary line.
  void BeginDetails(const std::string& summary, const std::string& id = "",
                    bool open = false);
  void EndDetails();
  void CollapsedJson(const std::string& summary, const std::string& json);
  void Image(const std::string& src, const std::string& alt,
             const std::string& title);
  void Raw(const std::string& s) { out_ += s; }
  bool Html() const { return format_ == ReportFormat::kHtml; }
  const std::string& body() const { return out_; }
  const std::vector<TocEntry>& toc() const { return toc_; }

  // The whole page: head (HTML: inline style), the title, the note, the
  // table of contents, the body and (HTML) the inline script.
  std::string Assemble(const std::string& title, const std::string& note) const;

 private:
  ReportFormat format_;
  std::string out_;
  std::vector<TocEntry> toc_;
};

}  // namespace ortholab
