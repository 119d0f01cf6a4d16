"""The studies behind the notebooks: each module computes, tables and draws what one notebook shows.

A notebook reads like its paper section because its steps live here: one module per
notebook (or pair of notebooks), named after it, each with the functions its cells call and
the template of its "What we found". Nothing here is imported by the estimators; a study
imports the package below it, never the other way round.
"""
