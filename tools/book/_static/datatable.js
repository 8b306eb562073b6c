// Sort and filter the generated tables (class "datatable"): click a column header to sort (again to reverse);
// type in the box above a table to keep only the rows that contain the text. No library, nothing fetched.
(function () {
  "use strict";
  function cellValue(row, i) {
    var cell = row.cells[i];
    return cell ? cell.textContent.trim() : "";
  }
  function compare(a, b) {
    var x = parseFloat(a), y = parseFloat(b);
    var numeric = a !== "" && b !== "" && !isNaN(x) && !isNaN(y) && isFinite(a) && isFinite(b);
    if (numeric) return x - y;
    return a.localeCompare(b, undefined, {numeric: true, sensitivity: "base"});
  }
  function makeSortable(table) {
    var head = table.tHead, body = table.tBodies[0];
    if (!head || !body) return;
    var headers = head.rows[0].cells;
    Array.prototype.forEach.call(headers, function (th, i) {
      th.classList.add("datatable-sortable");
      th.setAttribute("title", "sort by this column");
      th.addEventListener("click", function () {
        var dir = th.getAttribute("data-sort") === "asc" ? "desc" : "asc";
        Array.prototype.forEach.call(headers, function (h) { h.removeAttribute("data-sort"); });
        th.setAttribute("data-sort", dir);
        var rows = Array.prototype.slice.call(body.rows);
        rows.sort(function (r1, r2) {
          var c = compare(cellValue(r1, i), cellValue(r2, i));
          return dir === "asc" ? c : -c;
        });
        rows.forEach(function (r) { body.appendChild(r); });
      });
    });
    var box = document.createElement("input");
    box.type = "search";
    box.className = "datatable-filter";
    box.placeholder = "filter rows (" + body.rows.length + ")";
    box.setAttribute("aria-label", "filter the rows of the table below");
    box.addEventListener("input", function () {
      var q = box.value.toLowerCase();
      Array.prototype.forEach.call(body.rows, function (r) {
        r.style.display = r.textContent.toLowerCase().indexOf(q) >= 0 ? "" : "none";
      });
    });
    var holder = table.closest(".pst-scrollable-table-container") || table;
    holder.parentNode.insertBefore(box, holder);
  }
  function init() {
    Array.prototype.forEach.call(document.querySelectorAll("table.datatable"), makeSortable);
  }
  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", init);
  else init();
})();
