"""
The document model: one list of blocks, rendered as Markdown and as HTML.

Both renderings come from the same blocks, so the two documents carry the same headings,
tables and figures. Backticks mark code in both; everything else is plain text.
"""

from __future__ import annotations

import html
import re
from typing import Iterable, Sequence

CSS = ('body{font-family:sans-serif;max-width:75em;margin:1em auto;padding:0 1em;'
       'line-height:1.4;color:#222}'
       'table{border-collapse:collapse;margin:0.5em 0 1em;font-size:0.9em}'
       'th,td{border:1px solid #bbb;padding:0.2em 0.5em}th{background:#eee}'
       'tbody tr:nth-child(even){background:#f7f7f7}td.bad{color:#b00;font-weight:bold}'
       'figure{margin:1em 0}img{max-width:100%;border:1px solid #ddd}'
       'figcaption{font-style:italic;font-size:0.9em}code{background:#f2f2f2;padding:0 0.2em}')


class Document:
    """Headings, paragraphs, lists, tables and images, rendered two ways."""

    def __init__(self):
        self.blocks: list[tuple] = []

    def heading(self, level: int, text: str):
        self.blocks.append(('heading', level, text))

    def para(self, text: str):
        self.blocks.append(('para', text))

    def bullets(self, items: Iterable[str]):
        items = list(items)
        if items:
            self.blocks.append(('bullets', items))

    def table(self, headers: Sequence[str], rows: Sequence[Sequence[str]],
              align: str | None = None):
        """``align``: one character per column, ``l`` or ``r`` (default: first l, rest r)."""
        align = align or 'l' + 'r' * (len(headers) - 1)
        self.blocks.append(('table', list(headers), [list(r) for r in rows], align))

    def image(self, filename: str, caption: str):
        self.blocks.append(('image', filename, caption))

    def markdown(self) -> str:
        """Return the blocks as Markdown, separated by blank lines."""
        render = {'heading': lambda level, text: '#' * level + ' ' + text,
                  'para': lambda text: text,
                  'bullets': lambda items: '\n'.join(f'- {item}' for item in items),
                  'table': _markdown_table,
                  'image': lambda filename, caption: f'![{caption}]({filename})\n\n*{caption}*'}
        return '\n\n'.join(render[block[0]](*block[1:]) for block in self.blocks) + '\n'

    def html(self, title: str) -> str:
        """Return the blocks as a standalone HTML page titled ``title``."""
        render = {'heading': _html_heading,
                  'para': lambda text: f'<p>{_inline(text)}</p>',
                  'bullets': lambda items: '<ul>' + ''.join(
                      f'<li>{_inline(item)}</li>' for item in items) + '</ul>',
                  'table': _html_table,
                  'image': _html_image}
        body = [render[block[0]](*block[1:]) for block in self.blocks]
        return ('<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
                f'<title>{html.escape(title)}</title>\n<style>{CSS}</style>\n</head>\n'
                '<body>\n' + '\n'.join(body) + '\n</body>\n</html>\n')


def _markdown_table(headers: Sequence[str], rows: Sequence[Sequence[str]], align: str) -> str:
    def cell(text):
        return str(text).replace('|', '\\|').replace('\n', ' ')
    lines = ['| ' + ' | '.join(cell(h) for h in headers) + ' |',
             '|' + '|'.join('---:' if a == 'r' else '---' for a in align) + '|']
    lines += ['| ' + ' | '.join(cell(c) for c in row) + ' |' for row in rows]
    return '\n'.join(lines)


def _inline(text: str) -> str:
    return re.sub(r'`([^`]+)`', r'<code>\1</code>', html.escape(str(text)))


def _html_heading(level: int, text: str) -> str:
    anchor = re.sub(r'[^a-z0-9]+', '-', text.lower()).strip('-')
    return f'<h{level} id="{anchor}">{_inline(text)}</h{level}>'


def _html_table(headers: Sequence[str], rows: Sequence[Sequence[str]], align: str) -> str:
    style = ['left' if a == 'l' else 'right' for a in align]
    head = ''.join(f'<th style="text-align:{s}">{_inline(h)}</th>'
                   for h, s in zip(headers, style))
    lines = [''.join(f'<td style="text-align:{s}"'
                     + (' class="bad"' if 'VIOLATED' in str(c) else '')
                     + f'>{_inline(c)}</td>' for c, s in zip(row, style))
             for row in rows]
    rows_html = ''.join(f'<tr>{line}</tr>' for line in lines)
    return f'<table><thead><tr>{head}</tr></thead><tbody>{rows_html}</tbody></table>'


def _html_image(filename: str, caption: str) -> str:
    src = html.escape(filename, quote=True)
    return (f'<figure><img src="{src}" alt="{html.escape(caption, quote=True)}">'
            f'<figcaption>{_inline(caption)}</figcaption></figure>')
