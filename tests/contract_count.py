"""pytest plugin: print the contract corpus by category at the end of the session
(``python -m pytest tests/cli/test_contract_*.py -p contract_count``)."""

import contract_check


def pytest_terminal_summary(terminalreporter):
    corpus = contract_check.CORPUS
    terminalreporter.write_sep("-", f"contract corpus: {sum(corpus.values())} bad inputs")
    for category, count in sorted(corpus.items()):
        terminalreporter.write_line(f"{count:6d}  {category}")
