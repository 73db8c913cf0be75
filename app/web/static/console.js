// The console's few scripts: reload a live page when its run ends, keep focus on the answer field,
// and keep what the operator is typing when the question they are answering arrives again.
(function () {
  function refusalOf(question) {
    var refusal = question.querySelector("#refusal");
    return refusal ? refusal.textContent : "";
  }
  // An event stream that opens (the page's first, or one reconnected after a network drop) sends
  // every panel as it stands, the question the page already shows among them: swapped in, it
  // would empty the fields the operator has begun to fill. The same question with the same
  // refusal is left as it is; a new question, or a refused answer, is swapped in.
  document.body.addEventListener("htmx:sseBeforeMessage", function (event) {
    var target = event.target;
    if (!target || target.id !== "panel-question") { return; }
    var shown = target.querySelector("#question");
    if (!shown) { return; }
    var incoming = new DOMParser().parseFromString(event.detail.data, "text/html").querySelector("#question");
    if (incoming && incoming.dataset.question === shown.dataset.question && refusalOf(incoming) === refusalOf(shown)) {
      event.preventDefault();
    }
  });
  document.body.addEventListener("htmx:sseClose", function (event) {
    if (event.detail && event.detail.type === "message") { window.location.reload(); }
  });
  document.body.addEventListener("htmx:afterSwap", function (event) {
    var target = event.detail.target;
    if (target && target.id === "panel-question") {
      var field = target.querySelector("[autofocus]");
      if (field) { field.focus(); }
    }
  });
  document.body.addEventListener("htmx:sseMessage", function (event) {
    var target = event.target;
    if (target && target.id === "panel-question") {
      var field = target.querySelector("[autofocus]");
      if (field && document.activeElement === document.body) { field.focus(); }
    }
  });
})();
