"""The paper's reference numbers (``paper_reference.csv``), installed as the package-data
package ``ippbench.paper_tables`` (:func:`ippbench.resources.paper_reference_csv`).

No code: this file only makes the folder a regular package, so that the data is found the
same way in an installed wheel and in the source tree. ``generated/`` is output of
``ippbench tables`` and is not installed.
"""
