# Copyright 2026 exosuit_control developers
# SPDX-License-Identifier: Apache-2.0
"""
Copyright and license notices, in the spirit of ament_copyright (no wheel of it exists).

Every Python source begins (after a shebang, if any) with `# Copyright YEAR HOLDER` and
`# SPDX-License-Identifier: LICENSE`, LICENSE being package.xml's <license>.
"""

import re
import xml.etree.ElementTree as ET

from lint_scope import python_files, ROOT
import pytest

COPYRIGHT = re.compile(r'# Copyright (19|20)\d\d(-(19|20)\d\d)? \S.*')


def package_license():
    """Return the one <license> of package.xml."""
    licenses = [e.text for e in ET.parse(ROOT / 'package.xml').getroot().iter('license')]
    assert len(licenses) == 1, f'package.xml should name one license, names {licenses}'
    return licenses[0].strip()


def header_problem(text, license_id):
    """Return what is wrong with the header of a file's text, or None if nothing is."""
    lines = text.splitlines()
    if lines and lines[0].startswith('#!'):
        lines = lines[1:]
    if not lines or not COPYRIGHT.fullmatch(lines[0]):
        return 'no "# Copyright YEAR HOLDER" line first'
    if len(lines) < 2 or lines[1] != f'# SPDX-License-Identifier: {license_id}':
        return f'no "# SPDX-License-Identifier: {license_id}" line after the copyright'
    return None


@pytest.mark.copyright
@pytest.mark.linter
def test_copyright():
    license_id = package_license()
    assert license_id == 'Apache-2.0'
    files = python_files()
    assert ROOT / 'exosuit_control' / '__init__.py' in files
    assert ROOT / 'bench' / 'pure.py' in files
    problems = [f'{path.relative_to(ROOT)}: {problem}' for path in files
                if (problem := header_problem(path.read_text(encoding='utf-8'), license_id))]
    assert not problems, 'Files without a copyright notice:\n' + '\n'.join(problems)


def test_header_check_finds_what_is_missing():
    good = '# Copyright 2026 exosuit_control developers\n# SPDX-License-Identifier: Apache-2.0\n'
    assert header_problem(good + '"""Doc."""\n', 'Apache-2.0') is None
    assert header_problem('#!/usr/bin/env python3\n' + good, 'Apache-2.0') is None
    assert header_problem('"""Doc."""\n' + good, 'Apache-2.0') is not None
    assert header_problem('', 'Apache-2.0') is not None
    assert header_problem('# Copyright 2026 someone\n', 'Apache-2.0') is not None
    assert header_problem(good, 'MIT') is not None
    assert header_problem(good.replace('2026 ', ''), 'Apache-2.0') is not None
