"""The live web page of a fleet run: a small HTTP server (:mod:`fleet.web.server`) and the one page
it serves (``fleet/web/static/``: HTML, JS and CSS shipped in the package, nothing from the internet)."""
