(define (domain two_rooms)
  (:requirements :strips :typing)
  (:types block robot dial)
  (:predicates
    (On ?x0 - block ?x1 - block)
    (OnTable ?x0 - block)
    (GripperOpen ?x0 - robot)
    (Holding ?x0 - robot ?x1 - block)
    (Clear ?x0 - block)
    (NextToTable ?x0 - robot)
    (NextToDial ?x0 - robot ?x1 - dial)
    (LightOn ?x0 - dial)
    (LightOff ?x0 - dial)
  )

  ; controller: MoveTableToDial(?robot0, ?dial0)
  (:action MoveTableToDial0
    :parameters (?robot0 - robot ?dial0 - dial)
    :precondition (and
        (GripperOpen ?robot0)
        (NextToTable ?robot0))
    :effect (and
        (NextToDial ?robot0 ?dial0)
        (not (NextToTable ?robot0)))
  )

  ; controller: Pick(?robot0, ?block0)
  (:action Pick0
    :parameters (?robot0 - robot ?block0 - block ?block1 - block)
    :precondition (and
        (Clear ?block0)
        (GripperOpen ?robot0)
        (NextToTable ?robot0)
        (On ?block0 ?block1)
        (OnTable ?block1))
    :effect (and
        (Clear ?block1)
        (Holding ?robot0 ?block0)
        (not (Clear ?block0))
        (not (GripperOpen ?robot0))
        (not (On ?block0 ?block1)))
  )

  ; controller: Pick(?robot0, ?block0)
  (:action Pick1
    :parameters (?robot0 - robot ?block0 - block)
    :precondition (and
        (Clear ?block0)
        (GripperOpen ?robot0)
        (NextToTable ?robot0)
        (OnTable ?block0))
    :effect (and
        (Holding ?robot0 ?block0)
        (not (Clear ?block0))
        (not (GripperOpen ?robot0))
        (not (OnTable ?block0)))
  )

  ; controller: Pick(?robot0, ?block0)
  (:action Pick2
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block)
    :precondition (and
        (Clear ?block0)
        (GripperOpen ?robot0)
        (NextToTable ?robot0)
        (On ?block0 ?block1)
        (On ?block0 ?block2)
        (On ?block1 ?block2)
        (OnTable ?block2))
    :effect (and
        (Clear ?block1)
        (Holding ?robot0 ?block0)
        (not (Clear ?block0))
        (not (GripperOpen ?robot0))
        (not (On ?block0 ?block1))
        (not (On ?block0 ?block2)))
  )

  ; controller: PutOnTable(?robot0)
  (:action PutOnTable0
    :parameters (?robot0 - robot ?block0 - block)
    :precondition (and
        (Holding ?robot0 ?block0)
        (NextToTable ?robot0))
    :effect (and
        (Clear ?block0)
        (GripperOpen ?robot0)
        (OnTable ?block0)
        (not (Holding ?robot0 ?block0)))
  )

  ; controller: Stack(?robot0, ?block0)
  (:action Stack0
    :parameters (?robot0 - robot ?block0 - block ?block1 - block)
    :precondition (and
        (Clear ?block0)
        (Holding ?robot0 ?block1)
        (NextToTable ?robot0)
        (OnTable ?block0))
    :effect (and
        (Clear ?block1)
        (GripperOpen ?robot0)
        (On ?block1 ?block0)
        (not (Clear ?block0))
        (not (Holding ?robot0 ?block1)))
  )

  ; controller: Stack(?robot0, ?block0)
  (:action Stack1
    :parameters (?robot0 - robot ?block0 - block ?block1 - block ?block2 - block)
    :precondition (and
        (Clear ?block0)
        (Holding ?robot0 ?block2)
        (NextToTable ?robot0)
        (On ?block0 ?block1)
        (OnTable ?block1))
    :effect (and
        (Clear ?block2)
        (GripperOpen ?robot0)
        (On ?block2 ?block0)
        (On ?block2 ?block1)
        (not (Clear ?block0))
        (not (Holding ?robot0 ?block2)))
  )

  ; controller: TurnOffDial(?robot0, ?dial0)
  (:action TurnOffDial0
    :parameters (?robot0 - robot ?dial0 - dial)
    :precondition (and
        (GripperOpen ?robot0)
        (LightOn ?dial0)
        (NextToDial ?robot0 ?dial0))
    :effect (and
        (LightOff ?dial0)
        (not (LightOn ?dial0)))
  )

  ; controller: TurnOnDial(?robot0, ?dial0)
  (:action TurnOnDial0
    :parameters (?robot0 - robot ?dial0 - dial)
    :precondition (and
        (GripperOpen ?robot0)
        (LightOff ?dial0)
        (NextToDial ?robot0 ?dial0))
    :effect (and
        (LightOn ?dial0)
        (not (LightOff ?dial0)))
  )
)
