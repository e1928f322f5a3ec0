// The dashboard's "spectrum" link: the live spectrum page with this page's ?token= and ?stream=.
const link = document.querySelector('[data-testid="spectrum-link"]');
if (link) {
  const params = new URLSearchParams(window.location.search);
  const passOn = new URLSearchParams();
  for (const key of ['token', 'stream']) if (params.get(key)) passOn.set(key, params.get(key));
  link.href = `/spectrum.html${passOn.size ? `?${passOn}` : ''}`;
}
