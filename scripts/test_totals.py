"""Sum every JUnit XML result under a folder and print one closing line of totals."""

import sys
import xml.etree.ElementTree as ET
from pathlib import Path


def main(root: str) -> int:
    tests = failed = skipped = 0
    for path in sorted([*Path(root).glob('*/pytest.xml'), *Path(root).glob('test_results/*.xml')]):
        try:
            tree = ET.parse(path)
        except ET.ParseError:
            continue
        root = tree.getroot()
        suites = [root] if root.tag == 'testsuite' else root.iter('testsuite')
        for s in suites:
            tests += int(s.get('tests', 0))
            failed += int(s.get('failures', 0)) + int(s.get('errors', 0))
            skipped += int(s.get('skipped', 0))
    passed = tests - failed - skipped
    print(f'total: {passed} passed, {failed} failed, {skipped} skipped')
    return 1 if failed or tests == 0 else 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else 'build'))
