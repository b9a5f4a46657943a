"""The HTML page of a report: summary.md rendered (markdown-it-py, CommonMark + tables) into one self-describing
page next to its PNGs, with a small load check a headless browser can read back: after every image has loaded
(or failed), ``<body data-render="ok|broken" data-images="loaded/total" data-height="px">``."""
from __future__ import annotations

import html
from pathlib import Path

CSS = """
body { font-family: system-ui, -apple-system, 'Segoe UI', sans-serif; margin: 2em auto; max-width: 1280px;
       padding: 0 1em; color: #1b1f24; line-height: 1.45; }
h1 { border-bottom: 2px solid #d0d7de; padding-bottom: .3em; }
h2 { border-bottom: 1px solid #d0d7de; padding-bottom: .2em; margin-top: 1.6em; }
table { border-collapse: collapse; margin: .6em 0; font-size: 14px; }
th, td { border: 1px solid #d0d7de; padding: 4px 8px; text-align: left; vertical-align: top; }
th { background: #f6f8fa; }
tr:nth-child(even) td { background: #fbfcfd; }
code { background: #f3f4f6; padding: 0 .25em; border-radius: 3px; font-size: 90%; }
img { max-width: 100%; border: 1px solid #e5e7eb; margin: .4em 0; }
.warn { color: #9a6700; }
"""

CHECK = """
<script>
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var ok = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length;
  var b = document.body;
  b.setAttribute('data-images', ok + '/' + imgs.length);
  b.setAttribute('data-tables', String(document.getElementsByTagName('table').length));
  b.setAttribute('data-height', String(Math.ceil(document.documentElement.scrollHeight)));
  b.setAttribute('data-render', ok === imgs.length ? 'ok' : 'broken');
});
</script>
"""


def markdown_to_html(text: str) -> str:
    """HTML of our report Markdown (headings, lists, tables, images, code spans)."""
    try:
        from markdown_it import MarkdownIt
    except ImportError:             # system-ROS machine without markdown-it-py: still readable
        return f'<pre>{html.escape(text)}</pre>'
    return MarkdownIt('commonmark', {'html': False}).enable('table').render(text)


def write_html(md_path: Path, title: str) -> Path:
    """Write index.html next to `md_path` (same content; images and links stay relative)."""
    body = markdown_to_html(md_path.read_text(encoding='utf-8'))
    page = ('<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            f'<title>{html.escape(title)}</title>\n<style>{CSS}</style>\n</head>\n<body>\n{body}\n{CHECK}</body>\n'
            '</html>\n')
    out = md_path.with_name('index.html')
    out.write_text(page, encoding='utf-8')
    return out
