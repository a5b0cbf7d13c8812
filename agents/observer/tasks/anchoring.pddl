; The anchoring domain of paper Sec. VI-A, with its naming made consistent.
;
; Naming scheme: every predicate names a state, never its arguments, and takes
; (?o - obj ?r - robot) in that order: "object ?o is <state> for robot ?r".
; The paper mixes has-x / robot-has, ready-to-point / ready-to-point-at-x and
; object-detected / object-x-detected-for-y: argument placeholders inside a name
; restate the typed parameter list and drift from it (exactly the paper's slips),
; so the names are the paper's majority spelling without placeholders:
; has, object-anchored, object-detected, ready-to-point, ready-to-observe.
; Actions keep the paper's names so that its plan reads the same.
;
; One change of meaning, written down because the paper's text and its domain
; disagree: the text says "the pick up action requires detecting object X, which
; in turn requires the object to be anchored", and Fig. 11 detects by the stored
; model before picking, so pick-up requires object-detected (the paper's listing
; says object-anchored). Observing the gesture both anchors and detects the object
; (the pointed-at cluster is found in the OA's own cloud), so point has both
; effects. The paper's example problem still yields exactly the paper's plan, and
; with the symbol already anchored the plan is detect-object then pick-up.
;
; Several tasks in one session (protocol 1.2, issue 15 item 6): the gripper holds
; one object. hand-empty says it holds none; pick-up needs it, put-down (at a free
; spot the observer chooses) and place (at the task's point, only for the object
; the task names as place-target) give it back. So a pick-up while carrying
; another object plans put-down first, and bring is pick-up then place.
; (hand-empty ?r) and (placed ?o ?r) break the (?o ?r) naming rule only where the
; state has no object.
(define (domain gesture-anchoring)
  (:requirements :strips :typing)
  (:types obj robot)
  (:predicates
    (has ?o - obj ?r - robot)
    (hand-empty ?r - robot)
    (place-target ?o - obj ?r - robot)
    (placed ?o - obj ?r - robot)
    (object-anchored ?o - obj ?r - robot)
    (object-detected ?o - obj ?r - robot)
    (ready-to-point ?o - obj ?r - robot)
    (ready-to-observe ?o - obj ?r - robot))

  (:action pick-up
    :parameters (?o - obj ?r - robot)
    :precondition (and (object-detected ?o ?r) (hand-empty ?r))
    :effect (and (has ?o ?r) (not (hand-empty ?r))))

  (:action put-down
    :parameters (?o - obj ?r - robot)
    :precondition (has ?o ?r)
    :effect (and (hand-empty ?r) (not (has ?o ?r))))

  (:action place
    :parameters (?o - obj ?r - robot)
    :precondition (and (has ?o ?r) (place-target ?o ?r))
    :effect (and (placed ?o ?r) (hand-empty ?r) (not (has ?o ?r))))

  (:action point
    :parameters (?o - obj ?gesturer - robot ?observer - robot)
    :precondition (and (ready-to-point ?o ?gesturer)
                       (ready-to-observe ?o ?observer))
    :effect (and (object-anchored ?o ?observer)
                 (object-detected ?o ?observer)))

  (:action move-to-pointing
    :parameters (?o - obj ?gesturer - robot)
    :precondition (object-detected ?o ?gesturer)
    :effect (ready-to-point ?o ?gesturer))

  (:action move-to-observation
    :parameters (?o - obj ?observer - robot ?gesturer - robot)
    :precondition (ready-to-point ?o ?gesturer)
    :effect (ready-to-observe ?o ?observer))

  (:action detect-object
    :parameters (?o - obj ?r - robot)
    :precondition (object-anchored ?o ?r)
    :effect (object-detected ?o ?r)))
