"""Results prose that types no result by hand (issue 47 item 5): what a scan of a markdown
source counts as a number typed by hand, once references, code, comments, link targets and
generated blocks are taken out.

A result is a decimal (0.83, -3.8), a share (95%), a ratio (4x), a range (4-12, 0.83-0.88) or
an interval (N [...]). Names and settings are not: beta 10000, (64, 64), 25k steps, seeds 0 1 2,
Fig. 4b, A.4.1, 2026-12-22. A threshold the code uses is quoted through a reference too
({{const NAME}}), so the page says what the code does.
"""
import re

_GENERATED = re.compile(r'<!-- (table|verdicts|separation): \S+ -->\n.*?<!-- end \1 -->',
                        re.S)
_REFERENCE = re.compile(r'\{\{[^{}]*\}\}')
_CODE_BLOCK = re.compile(r'```.*?```', re.S)
_CODE = re.compile(r'`[^`\n]*`')
_COMMENT = re.compile(r'<!--.*?-->', re.S)
_LINK_TARGET = re.compile(r'\]\([^)]*\)')
_DATE = re.compile(r'\b\d{4}-\d{2}-\d{2}\b')
_LEVEL = re.compile(r'\b95% (?:bootstrap )?(?:confidence )?interval')   # the intervals' level
_SECTION = re.compile(r'\b(?:[A-Z]\.\d+(?:\.\d+)*|(?:Fig|Eq|Sec|Section|Table|Theorem|Lemma|Algorithm)\.? ?\d+(?:\.\d+)*[a-z]?)\b')
HAND = re.compile(
    r'(?<![\w.])-?\d+\.\d+(?![\w.])'          # a decimal
    r'|\b\d+(?:\.\d+)?\s?%'                     # a share
    r'|\b\d+(?:\.\d+)?x\b'                      # a ratio
    r'|(?<![\w.])\d+(?:\.\d+)?[-\u2013]\d+(?:\.\d+)?(?![\w.])'   # a range
    r'|\d\s\[')                                 # an interval


def prose_of(text):
    """The text a reader reads as written by hand: without references, code, comments, link
    targets, generated blocks, dates and section names."""
    for pattern in (_GENERATED, _CODE_BLOCK, _COMMENT, _REFERENCE, _CODE, _LINK_TARGET, _DATE,
                    _LEVEL, _SECTION):
        text = pattern.sub(lambda m: ' ' + '\n' * m.group(0).count('\n'), text)   # keep lines
    return text


def typed_numbers(text):
    """[(line number, the number as typed)] of every result typed by hand in a markdown
    source."""
    clean = prose_of(text)
    out = []
    for n, line in enumerate(clean.splitlines(), 1):
        out += [(n, m.group(0)) for m in HAND.finditer(line)]
    return out
