"""The headless-browser helper's install step without touching the machine: found on PATH, not root, no apt-get,
an unknown package (apt-get update, then install), a failed install (the reason is kept); and the page check of an
HTML report parsed from a DOM."""
import subprocess
import types

import pytest

from hexaglide_hil.recording import browser


@pytest.fixture
def fake(monkeypatch, tmp_path):
    state = types.SimpleNamespace(installed=False, euid=0, apt=True, calls=[], outputs=[])

    def which(name):
        if name == 'apt-get':
            return '/usr/bin/apt-get' if state.apt else None
        return '/usr/bin/chromium' if state.installed and name == 'chromium' else None

    def run(cmd, **kw):
        state.calls.append(cmd[:3])
        rc, out = state.outputs.pop(0)
        if cmd[:2] == ['apt-get', 'install'] and rc == 0:
            state.installed = True
        return subprocess.CompletedProcess(cmd, rc, out, '')
    monkeypatch.setattr(browser.shutil, 'which', which)
    monkeypatch.setattr(browser.subprocess, 'run', run)
    monkeypatch.setattr(browser.os, 'geteuid', lambda: state.euid)
    monkeypatch.setattr(browser, 'LOCK', tmp_path / 'lock')
    monkeypatch.delenv('HEXAGLIDE_CHROMIUM', raising=False)
    return state


def test_bag_browser_found_without_installing(fake):
    fake.installed = True
    assert browser.ensure_chromium() == ('/usr/bin/chromium', '') and not fake.calls


def test_bag_browser_says_why_it_cannot_install(fake):
    fake.euid = 1000
    path, why = browser.ensure_chromium()
    assert path is None and 'not root' in why and 'apt-get install -y chromium' in why
    fake.apt = False
    path, why = browser.ensure_chromium()
    assert path is None and 'no apt-get' in why
    path, why = browser.ensure_chromium(install=False)
    assert path is None and 'not allowed' in why and not fake.calls


def test_bag_browser_installs_with_apt_update_when_the_package_is_unknown(fake):
    fake.outputs = [(100, 'E: Unable to locate package chromium'), (0, 'Hit:1 ...'), (0, 'Setting up chromium')]
    assert browser.ensure_chromium() == ('/usr/bin/chromium', '')
    assert fake.calls == [['apt-get', 'install', '-y'], ['apt-get', 'update'], ['apt-get', 'install', '-y']]


def test_bag_browser_failed_install_keeps_the_reason(fake):
    fake.outputs = [(100, 'E: Could not get lock /var/lib/dpkg/lock-frontend')]
    path, why = browser.ensure_chromium()
    assert path is None and 'Could not get lock' in why and fake.calls == [['apt-get', 'install', '-y']]


def test_bag_browser_reads_the_page_check_from_the_dom(monkeypatch, tmp_path):
    dom = ('<html><head></head><body data-images="6/7" data-tables="3" data-height="4200" data-render="broken">'
           '<h1>x</h1></body></html>')
    monkeypatch.setattr(browser, '_run', lambda *a, **k: subprocess.CompletedProcess(a, 0, dom, ''))
    page = tmp_path / 'index.html'
    page.write_text('<html></html>')
    r = browser.render(page, '/usr/bin/chromium')
    assert (r.render, r.images, r.tables, r.height) == ('broken', '6/7', 3, 4200) and r.screenshot is None
